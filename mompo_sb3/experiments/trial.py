"""One trial: train one seed of one setting, evaluate it periodically, write its results.

A trial's folder holds ``eval.csv`` (one row per evaluation, flushed as it goes: progress is
visible while it runs), ``trajectories.csv`` (the final evaluation's positions, for figures that
measure ``final_distance``) and, last, ``result.json`` (status ``done`` or ``failed`` with the
error): only trials with a ``result.json`` of status ``done`` enter the aggregates, so a killed
trial leaves no half-counted result.
"""

from __future__ import annotations

import csv
import json
import os
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mompo_sb3.experiments.config import ConfigError, Setting, TeacherSpec, Trial, resolve_teacher_source
from mompo_sb3.presets import suite_action_repeat

#: Extra per-evaluation measures a figure may ask for (``Figure.measures``).
MEASURES = ("final_distance", "teacher_kl", "learned_epsilon")


def make_push_right_teacher(path: Path) -> Path:
    """A misleading point_mass teacher: mean action (+0.8, 0) everywhere, stddev ~0.31 (it drives into the wall x = +0.3)."""
    import torch as th

    from mompo_sb3.mompo import MOMPO

    model = MOMPO(
        "MlpPolicy", "mompo/point_mass-line-x-v0", seed=123, policy_kwargs={"net_arch": {"pi": [64, 64], "qf": [64]}}
    )
    with th.no_grad():
        model.policy.actor.mean_head.weight.zero_()
        model.policy.actor.mean_head.bias.copy_(th.tensor([0.8, 0.0]))
        model.policy.actor.stddev_head.weight.zero_()
        model.policy.actor.stddev_head.bias.fill_(-1.0)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.zip")
    model.save(tmp)
    os.replace(tmp, path)  # atomic: trials building it at once never read a half-written file
    return path


#: Teachers built for an experiment (``TeacherSpec(source="factory:NAME")``), written once per sweep.
TEACHER_FACTORIES: dict[str, Callable[[Path], Path]] = {"point_mass-push-right": make_push_right_teacher}


def teacher_path(source: str, cache_dir: Path | None) -> Path:
    if source.startswith("factory:"):
        name = source[len("factory:") :]
        if name not in TEACHER_FACTORIES:
            raise ConfigError(f"unknown teacher factory {name!r}; known: {sorted(TEACHER_FACTORIES)}")
        if cache_dir is None:
            import tempfile

            cache_dir = Path(tempfile.mkdtemp(prefix="mompo_teachers_"))
        cache_dir.mkdir(parents=True, exist_ok=True)
        path = cache_dir / f"{name}.zip"
        return path if path.is_file() else TEACHER_FACTORIES[name](path)
    return resolve_teacher_source(source)


def build_teacher(spec: TeacherSpec, cache_dir: Path | None):
    """The :class:`~mompo_sb3.Teacher` (or :class:`~mompo_sb3.SwitchingTeacher`) of a spec."""
    from mompo_sb3.teachers import SwitchingTeacher, Teacher

    if spec.switch is not None:
        sw = spec.switch
        below = Teacher.load(teacher_path(sw.below, cache_dir))
        above = Teacher.load(teacher_path(sw.above, cache_dir))
        return SwitchingTeacher(sw.feature_index, sw.threshold, below, above)
    assert spec.source is not None
    teacher = Teacher.load(teacher_path(spec.source, cache_dir))
    return teacher if spec.stddev_scale is None else teacher.with_stddev_scale(spec.stddev_scale)


def env_kwargs_of(setting: Setting) -> dict[str, Any]:
    """The env's keywords: the preset's env options, then the setting's."""
    kwargs: dict[str, Any] = {}
    if setting.preset is not None:
        from mompo_sb3.presets import get_preset

        kwargs.update(get_preset(setting.preset).env_kwargs)
    kwargs.update(setting.env_kwargs)
    return kwargs


def make_env(setting: Setting):
    import gymnasium as gym

    import mompo_envs  # noqa: F401  (registers the ids)

    return gym.make(setting.env_id, **env_kwargs_of(setting))


def build_agent(setting: Setting, seed: int, env, cache_dir: Path | None):
    """The agent of a setting (MOMPO, from a preset or not, or SB3's SAC)."""
    if setting.algo == "sac":
        from stable_baselines3 import SAC

        return SAC("MlpPolicy", env, seed=seed, **dict(setting.agent))
    from mompo_sb3.mompo import MOMPO

    kwargs: dict[str, Any] = {"epsilon": setting.epsilon_task, **dict(setting.agent)}
    if setting.teachers:
        kwargs["teachers"] = {spec.name: build_teacher(spec, cache_dir) for spec in setting.teachers}
        eps = setting.teacher_epsilon
        kwargs["teacher_epsilon"] = list(eps) if isinstance(eps, tuple | list) else eps
    if setting.preset is not None:
        return MOMPO.preset(setting.preset, "MlpPolicy", env, seed=seed, **kwargs)
    return MOMPO("MlpPolicy", env, seed=seed, **kwargs)


def _diag_gaussian_kl(mu_p, std_p, mu_q, std_q) -> np.ndarray:  # KL(p || q) per state, summed over dimensions
    var_p, var_q = std_p**2, std_q**2
    return (np.log(std_q / std_p) + (var_p + (mu_p - mu_q) ** 2) / (2 * var_q) - 0.5).sum(-1)


def evaluate(model, setting: Setting, trial: Trial, episodes: int, cache: dict) -> tuple[dict[str, float], list[dict]]:
    """Deterministic episodes on seeds 10000 + k: return, and the figure's measures over the visited states."""
    env = cache.setdefault("eval_env", make_env(setting))
    returns, finals, visited, traj_rows = [], [], [], []
    for episode in range(episodes):
        obs, _ = env.reset(seed=10_000 + episode)
        done, total, t = False, 0.0, 0
        while not done:
            visited.append(obs)
            if "final_distance" in trial.measures:
                traj_rows.append({"episode": episode, "t": t, "x": float(obs[0]), "y": float(obs[1])})
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            t += 1
            done = terminated or truncated
        if "final_distance" in trial.measures:
            traj_rows.append({"episode": episode, "t": t, "x": float(obs[0]), "y": float(obs[1])})
            finals.append(float(np.linalg.norm(obs[:2])))
        returns.append(total)
    row: dict[str, float] = {"return_mean": float(np.mean(returns)), "return_std": float(np.std(returns))}
    if finals:
        row["final_distance_median"] = float(np.median(finals))
        row["final_distance_mean"] = float(np.mean(finals))
        for k, d in enumerate(finals):
            row[f"final_distance_{k}"] = d
    states = np.asarray(visited, dtype=np.float32)
    if "teacher_kl" in trial.measures and setting.teachers:
        import torch as th

        obs_t = th.as_tensor(states)
        with th.no_grad():
            mu, std = model.policy.distribution(obs_t)
            teachers = cache.setdefault(
                "teachers", {s.name: build_teacher(s, cache.get("cache_dir")) for s in setting.teachers}
            )
            for name, teacher in teachers.items():
                t_mu, t_std = teacher.distribution(obs_t)
                kl = _diag_gaussian_kl(mu.numpy(), std.numpy(), t_mu.numpy(), t_std.numpy())
                row[f"kl_{name}"] = float(kl.mean())
    if "learned_epsilon" in trial.measures and setting.teacher_epsilon == "learned":
        eps = model.teacher_epsilons(states).mean(axis=0)
        for spec, value in zip(setting.teachers, eps, strict=True):
            row[f"epsilon_{spec.name}"] = float(value)
    return row, traj_rows


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str))
    os.replace(tmp, path)


def read_result(trial_dir: Path) -> dict | None:
    path = trial_dir / "result.json"
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        return None


def run_trial(
    trial: Trial,
    trial_dir: Path,
    report: Callable[[dict], None] | None = None,
    threads: int = 1,
    cache_dir: Path | None = None,
) -> dict:
    """Train and evaluate one trial; returns (and writes) its result. Finished trials are not redone.

    A trial that raises is recorded as ``failed`` with its message (``result.json``) and the error re-raised.
    """
    trial_dir.mkdir(parents=True, exist_ok=True)
    previous = read_result(trial_dir)
    if previous is not None and previous.get("status") == "done":
        if report is not None:
            report({**previous["final"], "skipped": 1})
        return previous
    (trial_dir / "trial.json").write_text(json.dumps(trial.to_dict(), indent=1, default=str))
    started = time.time()
    try:
        result = _train(trial, trial_dir, report, threads, cache_dir, started)
    except BaseException as err:
        _write_json(
            trial_dir / "result.json",
            {"status": "failed", "error": f"{type(err).__name__}: {err}", "traceback": traceback.format_exc(),
             "wall_s": time.time() - started, "trial_id": trial.trial_id},
        )  # fmt: skip
        raise
    _write_json(trial_dir / "result.json", result)
    return result


def _train(trial: Trial, trial_dir: Path, report, threads: int, cache_dir: Path | None, started: float) -> dict:
    import torch as th
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor

    th.set_num_threads(threads)
    setting, budget = trial.setting, trial.budget
    env = Monitor(make_env(setting))
    repeat = suite_action_repeat(env) or 1  # control steps per agent step (suite envs); 1 for other envs
    model = build_agent(setting, trial.seed, env, cache_dir)
    cache: dict[str, Any] = {"cache_dir": cache_dir}
    eval_path = trial_dir / "eval.csv"
    rows: list[dict] = []
    traj: list[dict] = []

    def record(control_steps: int, agent_steps: int) -> dict:
        nonlocal traj
        eval_started = time.time()
        row, traj = evaluate(model, setting, trial, budget.eval_episodes, cache)
        row = {"control_steps": control_steps, "agent_steps": agent_steps, "wall_s": round(eval_started - started, 2),
               "updates": int(getattr(model, "_n_updates", 0)), **row}  # fmt: skip
        rows.append(row)
        fields = list(rows[0])
        with open(eval_path, "w", newline="") as f:  # rewritten whole each time: a reader never sees half a row
            writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)
        if report is not None:
            report({k: v for k, v in row.items() if not k.startswith("final_distance_")})
        return row

    class Evaluate(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next_eval = budget.eval_every

        def _on_step(self) -> bool:
            control = self.num_timesteps * repeat
            if control >= self.next_eval:
                record(control, self.num_timesteps)
                self.next_eval += budget.eval_every
            return True

    record(0, 0)
    agent_steps = -(-budget.steps // repeat)
    model.learn(agent_steps, callback=Evaluate())
    final = (
        rows[-1]
        if rows[-1]["agent_steps"] == model.num_timesteps
        else record(model.num_timesteps * repeat, model.num_timesteps)
    )
    model.save(trial_dir / "model.zip")  # for videos (examples/render_policy.py); not a result file
    if traj:
        with open(trial_dir / "trajectories.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=["episode", "t", "x", "y"])
            writer.writeheader()
            writer.writerows(traj)
    return {"status": "done", "trial_id": trial.trial_id, "variant": trial.variant, "seed": trial.seed,
            "wall_s": time.time() - started, "final": final}  # fmt: skip
