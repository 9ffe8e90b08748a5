"""Longer (non-CI) learning checks of MOMPO, with learning curves.

    python examples/learning_check.py point_mass-origin --steps 60000
    python examples/learning_check.py mo-hopper-2obj --steps 60000      # needs mo-gymnasium
    python examples/learning_check.py point_mass-origin --fast          # bf16 + compiled update

``point_mass-origin``: the suite's mompo/point_mass-origin-v0, the task reward alone.
``mo-hopper-2obj``: mo-gymnasium's mo-hopper-2obj-v5 through its LinearReward wrapper, so
that ``info["vector_reward"]`` carries (forward, jump); MOMPO gets one critic head and one KL
bound per objective and no scalar task objective.

``--fast`` trains with ``bf16="auto"`` and ``compile="update"`` (written to
``--out``/TASK-fast/), to compare its curve with the default fp32 one.

Writes ``--out``/TASK/curve.csv (deterministic evaluations: return and, for the
multi-objective task, each objective's return), curve.png and summary.md.
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

import mompo_envs  # noqa: F401
from mompo_sb3 import MOMPO, cli
from mompo_sb3.evaluation import run_episodes
from mompo_sb3.runtime import FAST_OPTIONS

SMALL_NETS = dict(net_arch=dict(pi=[256, 256], qf=[256, 256]))


def make_env(task: str) -> gym.Env:
    if task == "point_mass-origin":
        return gym.make("mompo/point_mass-origin-v0")
    import mo_gymnasium as mo_gym

    return mo_gym.wrappers.LinearReward(mo_gym.make("mo-hopper-2obj-v5"), weight=np.array([1.0, 1.0]))


def evaluate(model: MOMPO, task: str, episodes: int, seed: int) -> dict:
    run = run_episodes(model, make_env(task), [seed + 1000 + episode for episode in range(episodes)])
    result = run.summary()
    for i, values in enumerate(np.asarray(run.vector_returns).T if run.vector_returns else []):
        result[f"objective_{i}_mean"] = float(values.mean())
    return result


class CurveRecorder(BaseCallback):
    def __init__(self, task: str, every: int, episodes: int, seed: int, rows: list, path: Path) -> None:
        super().__init__()
        self.task, self.every, self.episodes, self.seed, self.rows, self.path = task, every, episodes, seed, rows, path

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            self.rows.append({"step": self.num_timesteps, **evaluate(self.model, self.task, self.episodes, self.seed)})
            with open(self.path, "w", newline="") as f:  # rewritten each time: a checkpoint of the curve
                writer = csv.DictWriter(f, fieldnames=list(self.rows[-1]))
                writer.writeheader()
                writer.writerows(self.rows)
            print(self.rows[-1], flush=True)
        return True


@dataclasses.dataclass
class Args:
    task: str = dataclasses.field(metadata={"positional": True, "choices": ["point_mass-origin", "mo-hopper-2obj"]})
    steps: int = 60_000
    seed: int = 0
    eval_every: int = 5000
    eval_episodes: int = 5
    threads: int = 1
    out: Path = dataclasses.field(
        default=Path("outputs/learning_check"), metadata={"help": "(copy into docs/results deliberately)"}
    )
    fast: bool = dataclasses.field(default=False, metadata={"help": "bf16='auto' and compile='update'"})
    plot_only: bool = dataclasses.field(
        default=False, metadata={"help": "redraw curve.png/summary.md from an existing curve.csv"}
    )


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    th.set_num_threads(args.threads)
    out = args.out / (args.task + ("-fast" if args.fast else ""))
    out.mkdir(parents=True, exist_ok=True)
    if args.task == "point_mass-origin":
        kwargs, support = {}, dict(v_min=0.0, v_max=100.0)
    else:
        kwargs = dict(epsilon=None, vector_rewards={"forward": 0.1, "jump": 0.1})
        support = dict(v_min=-50.0, v_max=400.0)
    model = MOMPO("MlpPolicy", make_env(args.task), seed=args.seed, train_freq=1, learning_starts=5000,
                  policy_kwargs={**SMALL_NETS, **support}, learning_rate=3e-4, **kwargs, **(FAST_OPTIONS if args.fast else {}))  # fmt: skip
    rows: list = []
    if args.plot_only:
        with open(out / "curve.csv") as f:
            rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    else:
        model.learn(args.steps, callback=CurveRecorder(args.task, args.eval_every, args.eval_episodes, args.seed, rows,
                                                       out / "curve.csv"))  # fmt: skip
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    steps = [r["step"] for r in rows]
    ax.plot(
        steps, [r["return_mean"] for r in rows], label="return (scalarised)" if "objective_0_mean" in rows[0] else "return"
    )
    for key, label in (("objective_0_mean", "forward objective"), ("objective_1_mean", "jump objective")):
        if key in rows[0]:
            ax.plot(steps, [r[key] for r in rows], label=label)
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"mean return ({args.eval_episodes} deterministic episodes)")
    ax.set_title(f"MOMPO on {args.task} (seed {args.seed}{', bf16 + compiled' if args.fast else ''})")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "curve.png", dpi=120)
    last = rows[-1]
    summary = [f"# MOMPO learning check: {args.task}", "",
               f"Command: `python examples/learning_check.py {args.task} --steps {args.steps} --seed {args.seed}"
               f"{' --fast' if args.fast else ''}`"
               + (f" (stopped at {int(rows[-1]['step'])} steps; plotted with --plot-only)" if args.plot_only else ""), "",
               f"Final evaluation at {int(last['step'])} steps: return {last['return_mean']:.1f} +- {last['return_std']:.1f}"
               + "".join(f", {k} {v:.1f}" for k, v in last.items() if k.startswith("objective_")), "",
               "![curve](curve.png)"]  # fmt: skip
    (out / "summary.md").write_text("\n".join(summary) + "\n")
    print("\n".join(summary))


if __name__ == "__main__":
    main()
