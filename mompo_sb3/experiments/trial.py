"""One trial: train one seed of one setting, evaluate it periodically, write its results.

A trial's folder holds ``eval.csv`` (one row per evaluation, flushed as it goes: progress is
visible while it runs), ``progress.csv`` (the agent's training log: SB3's logger, e.g. the
temperatures and KLs of ``train/``, every 4 episodes and at each evaluation), ``trajectories.csv`` (the final
evaluation's positions, for figures that measure ``final_distance``) and, last, ``result.json``
(status ``done`` or ``failed`` with the error): only trials with a ``result.json`` of status
``done`` enter the aggregates, so a killed trial leaves no half-counted result.

With ``Budget.checkpoint_every``, a trial also writes ``checkpoint-N/`` (the model with its
optimisers and RNG states, the replay buffer, the training env's state and the rows of both logs
so far; N agent steps, taken between two rollouts, after the update of the last one) and then
``checkpoint.json`` naming it (the older folder is removed only after that): run again, a killed
or failed trial resumes from there and continues as the uninterrupted trial would (the same
updates, the same evaluations), and the checkpoint is removed when the trial is done.

A trial that another figure has already run to the end under the same output folder (the same env and its
options, agent, teachers and bounds, seed, training steps and evaluation schedule, measures: :func:`identity`;
labels and figures may differ) is not trained again: its files are copied in and ``reused.json`` names where
they came from (:func:`find_same_trial`). Delete the other figure's trial folder to train it anew.
"""

from __future__ import annotations

import csv
import json
import os
import pickle
import shutil
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mompo_sb3.evaluation import run_episodes
from mompo_sb3.experiments.config import Setting, Trial, agent_class
from mompo_sb3.experiments.teachers import build_teacher
from mompo_sb3.presets import preset_env_kwargs, suite_action_repeat

#: Extra per-evaluation measures a figure may ask for (``Figure.measures``).
MEASURES = ("final_distance", "teacher_kl", "learned_epsilon")


def env_kwargs_of(setting: Setting) -> dict[str, Any]:
    """The env's keywords: the preset's env options, then the setting's."""
    return preset_env_kwargs(setting.preset, setting.env_kwargs)


def make_env(setting: Setting):
    import gymnasium as gym

    import mompo_envs  # noqa: F401  (registers the ids)

    return gym.make(setting.env_id, **env_kwargs_of(setting))


def build_agent(setting: Setting, seed: int, env, cache_dir: Path | None):
    """The agent of a setting (MOMPO or SACWithTeachers, from a preset or not, or SB3's SAC)."""
    if setting.algo == "sac":
        from stable_baselines3 import SAC

        return SAC("MlpPolicy", env, seed=seed, **dict(setting.agent))
    cls = agent_class(setting)
    kwargs: dict[str, Any] = dict(setting.agent)
    if cls.__name__ == "MOMPO":  # SACWithTeachers' task step has no bound
        kwargs = {"epsilon": setting.epsilon_task, **kwargs}
    if setting.teachers:
        kwargs["teachers"] = {spec.name: build_teacher(spec, cache_dir) for spec in setting.teachers}
        eps = setting.teacher_epsilon
        kwargs["teacher_epsilon"] = list(eps) if isinstance(eps, tuple | list) else eps
    if setting.preset is not None:
        return cls.preset(setting.preset, "MlpPolicy", env, seed=seed, **kwargs)
    return cls("MlpPolicy", env, seed=seed, **kwargs)


def load_agent(setting: Setting, path: Path, env, force_reset: bool = True):
    """A saved agent of a setting (its class), on ``env``; ``force_reset=False`` keeps its last observation
    (for an ``env`` restored to the state the agent was saved in)."""
    if setting.algo == "sac":
        from stable_baselines3 import SAC

        return SAC.load(path, env=env, force_reset=force_reset)
    return agent_class(setting).load(path, env=env, force_reset=force_reset)


def _diag_gaussian_kl(mu_p, std_p, mu_q, std_q) -> np.ndarray:  # KL(p || q) per state, summed over dimensions
    var_p, var_q = std_p**2, std_q**2
    return (np.log(std_q / std_p) + (var_p + (mu_p - mu_q) ** 2) / (2 * var_q) - 0.5).sum(-1)


def evaluate(model, setting: Setting, trial: Trial, episodes: int, cache: dict) -> tuple[dict[str, float], list[dict]]:
    """Deterministic episodes on seeds 10000 + k: return, and the figure's measures over the visited states."""
    env = cache.setdefault("eval_env", make_env(setting))
    episodes_run = run_episodes(model, env, [10_000 + k for k in range(episodes)], record=True)
    returns, finals, traj_rows = episodes_run.returns, [], []
    for episode, path in enumerate(episodes_run.visited):
        if "final_distance" in trial.measures:
            traj_rows += [{"episode": episode, "t": t, "x": float(o[0]), "y": float(o[1])} for t, o in enumerate(path)]
            finals.append(float(np.linalg.norm(path[-1][:2])))
    visited = [o for path in episodes_run.visited for o in path[:-1]]  # the states the policy acted in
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


#: What a trial's results depend on: every field of its record but these (names, and the budget's bookkeeping).
_NAME_FIELDS = ("figure", "scale", "variant", "grid_values")
_SETTING_NAME_FIELDS = ("label", "seeds", "grid_keys")
_BUDGET_BOOKKEEPING = ("seeds", "checkpoint_every")
#: The files a reused trial copies from the one that ran.
REUSED_FILES = ("eval.csv", "progress.csv", "trajectories.csv", "model.zip")


def identity(trial: Trial | dict) -> dict:
    """The part of a trial's record that decides its results (:data:`_NAME_FIELDS` and the like left out), as JSON
    values: two trials with the same identity train the same agent on the same env with the same seed."""
    data = json.loads(json.dumps(trial.to_dict() if isinstance(trial, Trial) else trial, default=str))
    for key in _NAME_FIELDS:
        data.pop(key, None)
    for key in _SETTING_NAME_FIELDS:
        data.get("setting", {}).pop(key, None)
    for key in _BUDGET_BOOKKEEPING:
        data.get("budget", {}).pop(key, None)
    return data


def find_same_trial(trial: Trial, trial_dir: Path) -> Path | None:
    """A finished trial of another figure (or setting) under the same output folder as ``trial_dir``
    (``OUT/FIGURE/SCALE/trials/ID``) with ``trial``'s :func:`identity`, or None."""
    if len(trial_dir.parents) < 4:
        return None
    out, ours = trial_dir.parents[3], identity(trial)
    for record in sorted(out.glob("*/*/trials/*/trial.json")):
        other = record.parent
        if other.resolve() == trial_dir.resolve() or (other / "reused.json").is_file():
            continue
        result = read_result(other)
        if result is None or result.get("status") != "done":
            continue
        try:
            theirs = identity(json.loads(record.read_text()))
        except (OSError, json.JSONDecodeError):
            continue
        if theirs == ours:
            return other
    return None


def _reuse(trial: Trial, trial_dir: Path, donor: Path) -> dict:
    """Copy a finished identical trial's files into ``trial_dir`` (its result last) and note where from."""
    for name in REUSED_FILES:
        if (donor / name).is_file():
            shutil.copy2(donor / name, trial_dir / name)
    _write_json(trial_dir / "reused.json", {"from": str(donor), "trial_id": json.loads((donor / "trial.json").read_text())
                                            .get("variant", donor.name)})  # fmt: skip
    result = {**json.loads((donor / "result.json").read_text()), "trial_id": trial.trial_id, "reused_from": str(donor)}
    _write_json(trial_dir / "result.json", result)
    return result


def _check_finished_is_this_trial(trial: Trial, trial_dir: Path) -> None:
    """A finished trial's folder whose record is of another trial (the setting's agent, teachers or env changed
    under the same name, another budget) is a :class:`CheckpointError` naming what differs: its results are not
    this trial's."""
    try:
        theirs = identity(json.loads((trial_dir / "trial.json").read_text()))
    except (OSError, json.JSONDecodeError):
        return  # no record to compare (written by an older version): kept as it was
    ours = identity(trial)
    if theirs != ours:
        keys = sorted(k for k in set(ours) | set(theirs) if ours.get(k) != theirs.get(k))
        inner = {k: sorted(j for j in set(ours[k]) | set(theirs[k]) if ours[k].get(j) != theirs[k].get(j))
                 for k in keys if isinstance(ours.get(k), dict) and isinstance(theirs.get(k), dict)}  # fmt: skip
        raise CheckpointError(
            f"trial {trial.trial_id}: {trial_dir} holds a finished trial of another configuration (differs in "
            f"{keys}{'; ' + str(inner) if inner else ''}): move that folder away to run this trial, or give --out "
            "another folder"
        )


def run_trial(
    trial: Trial,
    trial_dir: Path,
    report: Callable[[dict], None] | None = None,
    threads: int = 1,
    cache_dir: Path | None = None,
    reuse: bool = True,
) -> dict:
    """Train and evaluate one trial; returns (and writes) its result. Finished trials are not redone;
    an unfinished one with a checkpoint resumes from it; with ``reuse``, one that another figure already ran
    to the end under the same output folder is copied from there (:func:`find_same_trial`).

    A trial that raises is recorded as ``failed`` with its message (``result.json``) and the error re-raised.
    """
    trial_dir.mkdir(parents=True, exist_ok=True)
    previous = read_result(trial_dir)
    if previous is not None and previous.get("status") == "done":
        _check_finished_is_this_trial(trial, trial_dir)
        if report is not None:
            report({**previous["final"], "skipped": 1})
        return previous
    (trial_dir / "trial.json").write_text(json.dumps(trial.to_dict(), indent=1, default=str))
    donor = find_same_trial(trial, trial_dir) if reuse and not (trial_dir / "checkpoint.json").is_file() else None
    if donor is not None:
        print(f"  {trial.trial_id}: the same trial ran as {donor}; its results are reused", flush=True)
        result = _reuse(trial, trial_dir, donor)
        if report is not None:
            report({**result["final"], "skipped": 1})
        return result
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
    remove_checkpoints(trial_dir)  # done: the model is saved, the buffer no longer needed
    return result


class CheckpointError(RuntimeError):
    """A trial's checkpoint that cannot be read, or that belongs to another trial."""


#: Budget keys a checkpoint may differ in from the trial resuming from it (a longer trial continues).
_RESUMABLE_CHANGES = ("steps", "checkpoint_every")


def _comparable(trial: dict) -> dict:
    data = json.loads(json.dumps(trial, default=str))
    for key in _RESUMABLE_CHANGES:
        data["budget"].pop(key, None)
    return data


def read_checkpoint(trial_dir: Path, trial: Trial) -> tuple[Path, dict] | None:
    """The trial's checkpoint folder and its state, or None when it has none.

    A pointer or state that cannot be read, a checkpoint of another trial (other settings, seed,
    evaluation schedule) or one past the trial's budget is a :class:`CheckpointError` naming the
    file and what to do; nothing is deleted.
    """
    pointer = trial_dir / "checkpoint.json"
    if not pointer.is_file():
        return None
    try:
        folder = trial_dir / json.loads(pointer.read_text())["folder"]
        state = json.loads((folder / "state.json").read_text())
        if not (folder / "model.zip").is_file():
            raise FileNotFoundError(f"{folder / 'model.zip'} is missing")
    except (OSError, KeyError, TypeError, json.JSONDecodeError) as err:
        raise CheckpointError(
            f"trial {trial.trial_id}: cannot read its checkpoint ({pointer}: {type(err).__name__}: {err}); "
            f"move {pointer} away to start the trial over"
        ) from err
    ours, theirs = _comparable(trial.to_dict()), _comparable(state.get("trial", {}))
    if ours != theirs:
        keys = sorted(k for k in set(ours) | set(theirs) if ours.get(k) != theirs.get(k))
        raise CheckpointError(
            f"trial {trial.trial_id}: its checkpoint {folder} is of another trial (differs in {keys}); "
            f"only {list(_RESUMABLE_CHANGES)} of the budget may change: move {pointer} away to start the trial over"
        )
    if state["control_steps"] > trial.budget.steps:
        raise CheckpointError(
            f"trial {trial.trial_id}: its checkpoint {folder} is at {state['control_steps']} control steps, past "
            f"the trial's budget of {trial.budget.steps}: give --steps >= {state['control_steps']}, or move {pointer} "
            "away to start the trial over"
        )
    return folder, state


def write_checkpoint(model, trial_dir: Path, state: dict) -> Path:
    """``checkpoint-N/`` (written under a temporary name, then renamed), then ``checkpoint.json`` naming it,
    then the older checkpoint folders removed: a trial killed at any point leaves one whole checkpoint."""
    name = f"checkpoint-{state['agent_steps']}"
    folder, partial = trial_dir / name, trial_dir / f".{name}.partial"
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir()
    model.save(partial / "model.zip")
    if getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(partial / "replay_buffer.pkl")
    (partial / "env_state.pkl").write_bytes(pickle.dumps(env_snapshot(model)))
    _write_json(partial / "state.json", state)
    shutil.rmtree(folder, ignore_errors=True)
    os.replace(partial, folder)
    _write_json(trial_dir / "checkpoint.json", {"folder": name, "agent_steps": state["agent_steps"],
                                                "control_steps": state["control_steps"]})  # fmt: skip
    remove_checkpoints(trial_dir, keep=name)
    return folder


def env_snapshot(model) -> dict:
    """The training env's state as the model steps it: the wrapped envs of its ``DummyVecEnv`` (pickled
    whole: the suite's envs carry their physics and RNG states, ``Monitor`` and ``TimeLimit`` their
    counts) and the action space's RNG (the warm-up's uniform actions). With the model's own save
    (its last observation, RNG states) and its replay buffer, a resumed trial steps as the uninterrupted one."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    if not isinstance(model.env, DummyVecEnv):
        raise TypeError(f"a trial checkpoint needs the model's env to be a DummyVecEnv, got {type(model.env).__name__}")
    return {"envs": list(model.env.envs), "action_space_rng": model.action_space.np_random.bit_generator.state}


def restore_env(snapshot: dict):
    """The env to load a checkpointed model on (the first of the snapshot's envs: trials train on one)."""
    (env,) = snapshot["envs"]
    return env


def restore_rngs(model, snapshot: dict) -> None:
    """After loading: the action space's RNG as saved, and no pending reset seed (SB3's load seeds the
    vector env again; the uninterrupted run used its seed at its first reset)."""
    model.action_space.np_random.bit_generator.state = snapshot["action_space_rng"]
    model.env._reset_seeds()  # VecEnv.seed(None) would draw a fresh seed from numpy's global RNG


def remove_checkpoints(trial_dir: Path, keep: str | None = None) -> None:
    for old in trial_dir.glob("checkpoint-*"):
        if old.name != keep and old.is_dir():
            shutil.rmtree(old)
    if keep is None:
        (trial_dir / "checkpoint.json").unlink(missing_ok=True)


def _write_csv(path: Path, rows: list[dict]) -> None:
    """The rows, their keys in order of first appearance, rewritten whole (a reader never sees half a row)."""
    fields: dict[str, None] = {}
    for row in rows:
        fields.update(dict.fromkeys(row))
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(fields))
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, path)


def training_logger(path: Path, rows: list[dict]):
    """An SB3 logger writing ``path`` (the rows so far, one more at each dump; new keys widen the header)."""
    from stable_baselines3.common.logger import KVWriter, Logger

    class TrainingLog(KVWriter):
        def write(self, key_values: dict, key_excluded: dict, step: int = 0) -> None:
            row = {}
            for key, value in key_values.items():
                if "csv" in (key_excluded.get(key) or ()):
                    continue
                row[key] = value.item() if hasattr(value, "item") else value
            rows.append(row)
            _write_csv(path, rows)

    return Logger(folder=str(path.parent), output_formats=[TrainingLog()])


def _train(trial: Trial, trial_dir: Path, report, threads: int, cache_dir: Path | None, started: float) -> dict:
    import torch as th
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor

    th.set_num_threads(threads)
    setting, budget = trial.setting, trial.budget
    checkpoint = read_checkpoint(trial_dir, trial)  # before anything is built: a bad one fails at once
    snapshot = None
    if checkpoint is not None and (checkpoint[0] / "env_state.pkl").is_file():
        try:
            snapshot = pickle.loads((checkpoint[0] / "env_state.pkl").read_bytes())
        except Exception as err:  # a truncated or foreign pickle
            raise CheckpointError(
                f"trial {trial.trial_id}: cannot read the env state {checkpoint[0] / 'env_state.pkl'} "
                f"({type(err).__name__}: {err}); move {trial_dir / 'checkpoint.json'} away to start the trial over"
            ) from err
    env = Monitor(make_env(setting)) if snapshot is None else restore_env(snapshot)
    repeat = suite_action_repeat(env) or 1  # control steps per agent step (suite envs); 1 for other envs
    cache: dict[str, Any] = {"cache_dir": cache_dir}
    eval_path, log_path = trial_dir / "eval.csv", trial_dir / "progress.csv"
    rows: list[dict] = []
    log_rows: list[dict] = []
    traj: list[dict] = []
    next_eval, next_checkpoint = budget.eval_every, budget.checkpoint_every
    if checkpoint is None:
        model = build_agent(setting, trial.seed, env, cache_dir)
    else:
        folder, state = checkpoint
        # with the env's state (checkpoints before it lack one: the env then starts a new episode)
        model = load_agent(setting, folder / "model.zip", env, force_reset=snapshot is None)
        if snapshot is not None:
            restore_rngs(model, snapshot)
        if (folder / "replay_buffer.pkl").is_file():
            try:
                model.load_replay_buffer(folder / "replay_buffer.pkl")
            except Exception as err:  # a truncated or foreign pickle
                raise CheckpointError(
                    f"trial {trial.trial_id}: cannot read the replay buffer {folder / 'replay_buffer.pkl'} "
                    f"({type(err).__name__}: {err}); move {trial_dir / 'checkpoint.json'} away to start the trial over"
                ) from err
        rows, log_rows, traj = list(state["rows"]), list(state["log_rows"]), list(state["traj"])
        next_eval, next_checkpoint = state["next_eval"], state["next_checkpoint"]
        started = time.time() - state["wall_s"]  # the wall clock of the segments before counts
        _write_csv(eval_path, rows)  # the rows past the checkpoint (if any) are redone
        print(f"  {trial.trial_id}: resuming from {folder.name} ({state['control_steps']} control steps)", flush=True)
    model.set_logger(training_logger(log_path, log_rows))

    def record(control_steps: int, agent_steps: int) -> dict:
        nonlocal traj
        eval_started = time.time()
        row, traj = evaluate(model, setting, trial, budget.eval_episodes, cache)
        row = {"control_steps": control_steps, "agent_steps": agent_steps, "wall_s": round(eval_started - started, 2),
               "updates": int(getattr(model, "_n_updates", 0)), **row}  # fmt: skip
        rows.append(row)
        _write_csv(eval_path, rows)
        # the training log gets a row at each evaluation too (SB3 dumps every 4 episodes: none in a short trial)
        model.logger.record("time/total_timesteps", agent_steps)
        model.logger.record("eval/return_mean", row["return_mean"])
        model.logger.dump(step=agent_steps)
        if report is not None:
            report({k: v for k, v in row.items() if not k.startswith("final_distance_")})
        return row

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            nonlocal next_eval
            control = self.num_timesteps * repeat
            if control >= next_eval:
                record(control, self.num_timesteps)
                next_eval += budget.eval_every
            return True

        def _on_rollout_start(self) -> None:  # the last rollout's transitions and its update are done
            nonlocal next_checkpoint
            control = self.model.num_timesteps * repeat
            if budget.checkpoint_every and control >= next_checkpoint and control < budget.steps:
                while next_checkpoint <= control:
                    next_checkpoint += budget.checkpoint_every
                state = {"trial": trial.to_dict(), "agent_steps": self.model.num_timesteps, "control_steps": control,
                         "wall_s": time.time() - started, "next_eval": next_eval, "next_checkpoint": next_checkpoint,
                         "rows": rows, "log_rows": log_rows, "traj": traj}  # fmt: skip
                write_checkpoint(self.model, trial_dir, state)

    if checkpoint is None:
        record(0, 0)
    agent_steps = -(-budget.steps // repeat)
    model.learn(max(agent_steps - model.num_timesteps, 0), callback=Evaluate(), reset_num_timesteps=checkpoint is None)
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
