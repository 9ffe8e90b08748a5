"""MOMPO through the RL Baselines3 Zoo's own command line (the ``zoo`` extra)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

rl_zoo3 = pytest.importorskip("rl_zoo3")

from mompo_sb3 import MOMPO  # noqa: E402
from mompo_sb3.zoo import HYPERPARAMS, register, sample_mompo_params  # noqa: E402


def zoo(tmp_path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mompo_sb3.zoo", *args], cwd=tmp_path, capture_output=True, text=True,
                          timeout=600, env={"MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"})  # fmt: skip


def test_train_through_the_zoo_cli_then_load_with_mompo(tmp_path):
    result = zoo(tmp_path, "train", "--algo", "mompo", "--env", "Pendulum-v1", "-n", "300", "--eval-freq", "-1",
                 "-f", "logs", "--seed", "0", "-params", "learning_starts:100")  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    saved = tmp_path / "logs" / "mompo" / "Pendulum-v1_1" / "Pendulum-v1.zip"
    model = MOMPO.load(saved)
    assert model.num_timesteps == 300 and model._n_updates == 200 and model.lr_schedule(1.0) == 3e-4
    assert model.predict(np.zeros(3, np.float32), deterministic=True)[0].shape == (1,)


def test_unknown_hyperparameter_and_teacher_are_named(tmp_path):
    result = zoo(tmp_path, "train", "--algo", "mompo", "--env", "Pendulum-v1", "-n", "10", "-params", "bogus_key:3")
    assert result.returncode != 0 and "unexpected keyword argument 'bogus_key'" in result.stderr
    result = zoo(tmp_path, "train", "--algo", "mompo", "--env", "mompo/point_mass-origin-v0", "-n", "10", "-params",
                 "teachers:{'x':'no-such-teacher'}")  # fmt: skip
    assert result.returncode != 0 and "'no-such-teacher' is neither a file nor a shipped teacher" in result.stderr


def test_registration_sampler_and_hyperparameter_file():
    import optuna
    import yaml

    register()
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_SAMPLER
    from rl_zoo3.utils import ALGOS

    assert ALGOS["mompo"] is MOMPO and HYPERPARAMS_SAMPLER["mompo"] is sample_mompo_params
    trial = optuna.trial.FixedTrial({"learning_rate": 1e-4, "epsilon": 0.05, "teacher_epsilon": 0.1,
                                     "n_action_samples": 10, "n_steps": 3, "train_freq": 2})  # fmt: skip
    kwargs = sample_mompo_params(trial, n_actions=2, n_envs=1, additional_args={})
    model = MOMPO("MlpPolicy", "mompo/point_mass-origin-v0", teachers=["point_mass-line-x"], **kwargs)
    assert model.n_action_samples == 10 and model.n_steps == 3
    configs = yaml.safe_load(HYPERPARAMS.read_text())
    import mompo_envs

    assert {"Pendulum-v1", *mompo_envs.ENV_IDS} <= set(configs)
