"""MOMPO in the RL Baselines3 Zoo (``rl_zoo3``), without patching the Zoo.

    pip install -e ".[zoo]"
    python -m mompo_sb3.zoo train --algo mompo --env mompo/point_mass-origin-v0 --eval-freq 5000 -n 30000
    python -m mompo_sb3.zoo train --algo mompo --env mompo/point_mass-origin-v0 -optimize --n-trials 10 -n 10000
    python -m mompo_sb3.zoo enjoy --algo mompo --env mompo/point_mass-origin-v0 -f logs/
    python -m mompo_sb3.zoo record_video --algo mompo --env mompo/point_mass-origin-v0 -f logs/ -n 500

``train``, ``enjoy`` and ``record_video`` are the Zoo's own command lines (every option of
theirs works: ``-conf``, ``--eval-freq``, ``-n``, ``--seed``, ``--save-freq``,
``--tensorboard-log``, ``-optimize``, ``--gym-packages`` ...). This module first registers
``mompo`` in the Zoo's algorithm table and hyperparameter-sampler table, imports the task
suite (so the ``mompo/...`` ids exist; ``--gym-packages mompo_envs`` works too) and, when no
``-conf`` is given, points ``train`` at the shipped ``mompo_sb3/zoo_hyperparams/mompo.yml``
(Pendulum-v1 and the six suite ids). Teachers in a hyperparameter file are file paths or
shipped teacher names (``teachers: {x: point_mass-line-x}``).

A hyperparameter key that MOMPO does not take fails as any Zoo algorithm does
(``TypeError: ... unexpected keyword argument 'KEY'``); an unknown teacher name fails with
``FileNotFoundError`` naming it and listing the shipped ones.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path
from typing import Any

HYPERPARAMS = Path(__file__).resolve().parent / "zoo_hyperparams" / "mompo.yml"
COMMANDS = ("train", "enjoy", "record_video")


def sample_mompo_params(trial: Any, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """The Optuna search space for MOMPO (the Zoo's sampler signature)."""
    return {
        "learning_rate": trial.suggest_float("learning_rate", 3e-5, 1e-3, log=True),
        "epsilon": trial.suggest_float("epsilon", 1e-3, 0.5, log=True),
        "teacher_epsilon": trial.suggest_float("teacher_epsilon", 1e-2, 0.5, log=True),
        "n_action_samples": trial.suggest_categorical("n_action_samples", [10, 20, 32]),
        "n_steps": trial.suggest_categorical("n_steps", [1, 3, 5]),
        "train_freq": trial.suggest_categorical("train_freq", [1, 2, 4, 8]),
    }


def register() -> None:
    """Add ``mompo`` to the Zoo's tables (idempotent) and register the suite's ids."""
    try:
        from rl_zoo3 import hyperparams_opt, utils
    except ImportError as err:  # pragma: no cover - depends on the extra
        raise ImportError("the RL Zoo integration needs rl_zoo3: pip install -e '.[zoo]'") from err
    import mompo_envs  # noqa: F401  (registers the suite ids)
    from mompo_sb3 import MOMPO

    utils.ALGOS["mompo"] = MOMPO
    hyperparams_opt.HYPERPARAMS_SAMPLER["mompo"] = sample_mompo_params


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    usage = (f"usage: python -m mompo_sb3.zoo {{{','.join(COMMANDS)}}} [the Zoo's options]\n"
             "  rl-baselines3-zoo's commands with MOMPO registered as --algo mompo (train: its hyperparameters from "
             f"{HYPERPARAMS.name} unless -conf is given); COMMAND --help lists the Zoo's options")  # fmt: skip
    if argv[:1] in (["-h"], ["--help"]):
        print(usage)
        return
    if not argv or argv[0] not in COMMANDS:
        raise SystemExit(f"{usage}\ngot {argv[:1]}")
    command, rest = argv[0], argv[1:]
    register()
    if command == "train" and not {"-conf", "--conf-file"} & set(rest):
        rest = ["-conf", str(HYPERPARAMS), *rest]
    sys.argv = [f"rl_zoo3.{command}", *rest]
    if command == "train":
        from rl_zoo3.train import train

        train()
    elif command == "enjoy":
        from rl_zoo3.enjoy import enjoy

        enjoy()
    else:
        runpy.run_module("rl_zoo3.record_video", run_name="__main__")


if __name__ == "__main__":
    main()
