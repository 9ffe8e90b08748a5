"""Train a teacher policy with MOMPO (or SB3's SAC), evaluate it and save it.

    python -m mompo_teachers.train point_mass-line-x --steps 100000 --seed 0
    python -m mompo_teachers.train point_mass-line-x --algo sac --steps 40000 --out teachers/zoo --name point_mass-line-x-sac
    python -m mompo_teachers.train humanoid-stand --steps 3000000 --seed 0 --fast &   # hours
    nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --steps 1000000 --threads 2 \
        --eval-freq 50000 --slim > runs/stand.log 2>&1 &                               # ~1.5-2 h on 2 cores

With ``--preset`` the agent is the preset's class built by ``.preset(NAME, ...)`` (MOMPO, or SACWithTeachers
for ``humanoid-sac``) and the envs take the preset's options
(``action_repeat``); ``--steps``, ``--eval-freq`` and ``--checkpoint-freq`` then count control steps
(dm_control's env steps), and each evaluation appends a row to ``runs/TASK-sSEED/eval.csv``:
control steps, agent steps, updates, wall clock, the deterministic return (mean, std over
``--eval-episodes``), and the critic check: the task critic's mean Q over the states of one
stochastic episode against their Monte Carlo discounted return.

``--algo sac`` trains SB3's SAC with its defaults (``learning_starts=1000``) instead; ``--set``
then passes SAC keywords. SAC zips are teachers like MOMPO's (``mompo_sb3.Teacher.load``: squashed
Gaussian with the exact tanh correction). Its entropy bonus does *not* make a point_mass line
teacher indifferent to the force its task does not reward (RESULTS.md, claim 2).

TASK is a suite id without the ``mompo/`` prefix and ``-v0`` suffix. Writes
``runs/TASK-sSEED/`` (progress.csv, evaluations, checkpoints with the latest replay buffer for
``--resume``: ``--buffer``) and, at the end, ``OUT/TASK.zip`` (the best evaluated model) with
``OUT/TASK.json`` (command, seed, steps, evaluation figures).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

import mompo_envs  # noqa: F401
from mompo_envs import check_action_repeat
from mompo_sb3 import MOMPO
from mompo_sb3.evaluation import run_episodes
from mompo_sb3.presets import get_preset, preset_env_kwargs
from mompo_sb3.runtime import FAST_OPTIONS, bf16_requests, resolve_bf16


def evaluate(model: BaseAlgorithm, env_id: str, episodes: int, seed: int, env_kwargs: dict | None = None) -> dict:
    """Deterministic evaluation: returns, the policy on the visited states (:func:`policy_statistics`),
    and for point_mass the fraction ending within the target.

    ``saturated``: the fraction of (state, action dimension) pairs of the episodes whose policy
    mean lies outside the action bounds (normalised units), where every sampled action is clipped
    to the same bound and that joint no longer explores.
    """
    env = gym.make(env_id, **(env_kwargs or {}))
    run = run_episodes(model, env, [seed + 10_000 + episode for episode in range(episodes)], record=True)
    returns, lengths = run.returns, run.lengths
    final_distances = [float(info["distance"]) for info in run.final_infos if "distance" in info]
    visited = [o for states in run.visited for o in states[:-1]]  # the states the policy acted in
    result = {
        "episodes": episodes,
        "return_mean": float(np.mean(returns)),
        "return_std": float(np.std(returns)),
        "episode_length_mean": float(np.mean(lengths)),
        **policy_statistics(model, visited),
    }
    if final_distances:
        target = env.unwrapped.target_size  # type: ignore[attr-defined]
        result["final_distance_mean"] = float(np.mean(final_distances))
        result["fraction_within_target"] = float(np.mean(np.asarray(final_distances) <= target))
        result["target_size"] = target
    return result


class BufferCheckpoint(CheckpointCallback):
    """SB3's ``CheckpointCallback``, with the replay buffer written atomically and, with
    ``keep_buffers="latest"``, only the newest one kept.

    A humanoid buffer pickle is ~650 MB (SB3 pickles the whole 1M capacity); ``--resume`` reads only
    the buffer of the latest checkpoint, so each older one is deleted once the newer one is complete
    (written to a temporary name, then renamed: a run killed while writing leaves no partial buffer).
    """

    def __init__(self, *args: Any, keep_buffers: str = "latest", **kwargs: Any) -> None:
        kwargs["save_replay_buffer"] = False  # written here instead
        super().__init__(*args, **kwargs)
        self.keep_buffers = keep_buffers

    @staticmethod
    def buffer_of(checkpoint: Path, name_prefix: str = "teacher") -> Path:
        """The replay buffer file beside a checkpoint zip (SB3's naming: PREFIX_replay_buffer_N_steps.pkl)."""
        return checkpoint.with_name(checkpoint.stem.replace(f"{name_prefix}_", f"{name_prefix}_replay_buffer_", 1) + ".pkl")

    def _on_step(self) -> bool:
        saving = self.n_calls % self.save_freq == 0
        result = super()._on_step()
        if saving and self.keep_buffers != "none" and getattr(self.model, "replay_buffer", None) is not None:
            newest = self.buffer_of(Path(self._checkpoint_path(extension="zip")), self.name_prefix)
            partial = newest.with_name(newest.stem + ".partial.pkl")
            self.model.save_replay_buffer(partial)  # type: ignore[attr-defined]
            partial.replace(newest)
            if self.keep_buffers == "latest":
                for older in newest.parent.glob(f"{self.name_prefix}_replay_buffer_*_steps.pkl"):
                    if older != newest:
                        older.unlink()
        return result


def load_latest_checkpoint(
    checkpoints: list[Path],
    algo_class: type[OffPolicyAlgorithm],
    env: Any,
    parser: argparse.ArgumentParser,
    flag: str = "--resume",
) -> tuple[Path, OffPolicyAlgorithm]:
    """The newest checkpoint that loads, and its model, for ``--resume`` or ``--export-only`` (``flag``: the
    option named in the messages).

    A run killed while SB3 wrote a checkpoint zip (written in place, not atomically) leaves a
    truncated newest file: it is skipped with a message naming it and the error, and not deleted
    (the resumed run writes a whole checkpoint over it when it reaches that step again); the one
    before it is used, with its replay buffer, which the callback deletes only after the newer
    buffer is complete. Every checkpoint unreadable is an error naming them all.
    """
    failures = []
    for checkpoint in reversed(checkpoints):
        try:
            return checkpoint, algo_class.load(checkpoint, env=env)
        except Exception as err:  # a truncated or foreign zip: SB3 raises ValueError, zipfile/torch others
            failures.append(f"{checkpoint.name} ({type(err).__name__}: {err})")
            print(f"{flag}: skipping the unreadable checkpoint {checkpoint} ({type(err).__name__}: {err})", file=sys.stderr)
    parser.error(f"{flag}: no checkpoint in the run folder can be read: " + "; ".join(failures))


def slim_teacher_zip(path: Path) -> None:
    """Rewrite a saved MOMPO zip with only the JSON data and the actor's weights.

    ``mompo_sb3.Teacher.load`` reads it as a teacher; it is no longer a resumable model (use the
    run's checkpoints for that). Cuts the paper-sized humanoid models from ~30 MB to <1 MB.
    """
    import io
    import zipfile

    with zipfile.ZipFile(path) as archive:
        data = archive.read("data")
        state = th.load(io.BytesIO(archive.read("policy.pth")), map_location="cpu", weights_only=True)
        version = archive.read("_stable_baselines3_version") if "_stable_baselines3_version" in archive.namelist() else b""
    actor = {k: v for k, v in state.items() if k.startswith(("actor.", "actor_features_extractor.", "obs_normalizer."))}
    buffer = io.BytesIO()
    th.save(actor, buffer)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("data", data)
        archive.writestr("policy.pth", buffer.getvalue())
        archive.writestr("_stable_baselines3_version", version)


def critic_check(model: MOMPO, env, seed: int, horizon_fraction: float = 0.5) -> tuple[float, float]:
    """(mean task Q, mean Monte Carlo discounted return) over the first half of one stochastic episode, both in
    reward units (a ``reward_scale`` divided out of Q).

    Q(s_t, a_t) with a_t the action taken (the policy's own sample; with several critics the
    lowest member's, as the target and the E-step use); the return-to-go is
    truncated at the episode's end, so only the first ``horizon_fraction`` of the states are
    used (gamma^250 = 0.08 of the tail is lost at gamma 0.99, 500 agent steps).
    """
    obs, _ = env.reset(seed=seed)
    observations, actions, rewards, done = [], [], [], False
    while not done:
        action, _ = model.predict(obs, deterministic=False)
        observations.append(obs)
        actions.append(action)
        obs, reward, terminated, truncated, _ = env.step(action)
        rewards.append(float(reward))
        done = terminated or truncated
    returns, running = np.zeros(len(rewards)), 0.0
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + model.gamma * running
        returns[t] = running
    keep = max(1, int(len(rewards) * horizon_fraction))
    policy = model.policy
    with th.no_grad():
        obs_t = th.as_tensor(np.asarray(observations[:keep]), dtype=th.float32)
        act_t = th.as_tensor(policy.scale_action(np.asarray(actions[:keep])), dtype=th.float32)
        features = policy.extract_features(obs_t, policy.critic_features_extractor)
        q = policy.lowest_q(model.critic(features, act_t))  # the task head's lowest member, as the target uses
    scales = model.reward_scales()
    if scales is not None:  # the critic learns scaled returns: compare in reward units
        q = q / scales.reshape(-1)[0].cpu()
    return float(q.mean()), float(returns[:keep].mean())


def policy_distribution(model: BaseAlgorithm, obs: Any) -> tuple[th.Tensor, th.Tensor]:
    """(mean, stddev) [B, D] of the policy's Gaussian in normalised units: MOMPO's, or SAC's before the tanh."""
    if isinstance(model, SAC):
        mean, log_std, _ = model.policy.actor.get_action_dist_params(obs)
        return mean, log_std.exp()
    if isinstance(model, MOMPO):
        return model.policy.distribution(obs)
    raise TypeError(f"policy statistics need a MOMPO or SAC model, got {type(model).__name__}")


def policy_statistics(model: BaseAlgorithm, observations: list) -> dict[str, Any]:
    """The policy on these observations (a list of the env's observations, arrays or dicts of arrays).

    ``saturated``: the fraction of mean components outside [-1, 1] (normalised units; for SAC the
    pre-tanh mean, which tanh squashes, so it says how often an action is pushed to a bound);
    ``dims_saturated_90pct``: action dimensions saturated in >= 90% of the states; ``stddev`` and
    ``mean_abs``: the mean stddev and |mean|; ``stddev_per_dim``: the mean stddev of each action
    dimension (a teacher that does not care about a dimension should be wide on it).
    """
    if isinstance(observations[0], dict):
        batch: Any = {key: np.stack([o[key] for o in observations]) for key in observations[0]}
    else:
        batch = np.stack(observations)
    with th.no_grad():
        obs, _ = model.policy.obs_to_tensor(batch)
        mean, stddev = policy_distribution(model, obs)
    per_dim = (mean.abs() > 1.0).float().mean(dim=0)
    return {
        "saturated": float(per_dim.mean()),
        "dims_saturated_90pct": int((per_dim >= 0.9).sum()),
        "stddev": float(stddev.mean()),
        "mean_abs": float(mean.abs().mean()),
        "stddev_per_dim": [round(float(v), 4) for v in stddev.mean(dim=0)],
    }


class EvalLog(BaseCallback):
    """Every ``eval_freq`` control steps: deterministic evaluation and the critic check, one CSV row each."""

    FIELDS = ("control_steps", "agent_steps", "updates", "wall_s", "return_mean", "return_std", "q_mean", "mc_return",
              "saturated")  # fmt: skip

    def __init__(self, env_id: str, env_kwargs: dict, path: Path, eval_freq: int, episodes: int, seed: int,
                 start_time: float, wall_offset: float = 0.0) -> None:  # fmt: skip
        super().__init__()
        self.env_id, self.env_kwargs, self.path, self.eval_freq = env_id, env_kwargs, path, eval_freq
        self.episodes, self.seed, self.start_time, self.wall_offset = episodes, seed, start_time, wall_offset
        self.repeat = int(env_kwargs.get("action_repeat", 1))
        self.next_at = 0
        self.best = -np.inf

    def _on_training_start(self) -> None:
        control = self.model.num_timesteps * self.repeat
        self.next_at = (control // self.eval_freq + 1) * self.eval_freq
        if not self.path.exists():
            self.path.write_text(",".join(self.FIELDS) + "\n")
        # a resumed run keeps its file's columns (older files have no ``saturated``)
        with open(self.path) as f:
            header = f.readline().strip().split(",")
        self.fields = [f for f in header if f in self.FIELDS] or list(self.FIELDS)

    def _on_step(self) -> bool:
        assert isinstance(self.model, MOMPO)
        control = self.model.num_timesteps * self.repeat
        if control < self.next_at:
            return True
        self.next_at += self.eval_freq
        result = evaluate(self.model, self.env_id, self.episodes, self.seed, self.env_kwargs)
        check_env = gym.make(self.env_id, **self.env_kwargs)
        q_mean, mc_return = critic_check(self.model, check_env, self.seed + 777 + control)
        values = {
            "control_steps": control,
            "agent_steps": self.model.num_timesteps,
            "updates": self.model._n_updates,
            "wall_s": round(time.time() - self.start_time + self.wall_offset, 1),
            "return_mean": round(result["return_mean"], 2),
            "return_std": round(result["return_std"], 2),
            "q_mean": round(q_mean, 3),
            "mc_return": round(mc_return, 3),
            "saturated": round(result["saturated"], 3),
        }
        with open(self.path, "a") as f:
            f.write(",".join(str(values[k]) for k in self.fields) + "\n")
        if result["return_mean"] > self.best:
            self.best = result["return_mean"]
            self.model.save(self.path.parent / "best_model")
        return True


def default_hyperparameters(task: str) -> dict:
    """The paper's settings; the critic support follows the [0, 1] rewards (v_max = 1 / (1 - gamma))."""
    return dict(policy_kwargs=dict(v_min=0.0, v_max=100.0))


def parse_overrides(items: list[str], what: str = "--set", keyword: str = "a MOMPO keyword") -> dict:
    """``["learning_rate=3e-4", "n_steps=3"]`` -> ``{"learning_rate": 0.0003, "n_steps": 3}`` (values as JSON)."""
    overrides = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"{what} {item!r}: expected KEY=VALUE with KEY {keyword}")
        try:
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            raise ValueError(f"{what} {item!r}: VALUE must be JSON (a number, true/false, a quoted string, a list)") from None
    return overrides


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m mompo_teachers.train", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("task", help="e.g. point_mass-line-x, humanoid-stand, humanoid-walk-upright-terminating")
    parser.add_argument("--steps", type=int, default=100_000, help="environment steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("teachers/zoo"), help="where the final teacher is written")
    parser.add_argument("--runs", type=Path, default=Path("runs"), help="logs and checkpoints")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--eval-freq", type=int, default=20_000, help="env steps between evaluations (best model kept)")
    parser.add_argument("--checkpoint-freq", type=int, default=100_000)
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--bf16", action="store_true", help="bf16 target-critic pass (compiled)")
    parser.add_argument(
        "--fast",
        action="store_true",
        help="bf16 target pass and online critic, compiled update (also switched on for a --resume'd model)",
    )
    parser.add_argument(
        "--net-arch",
        choices=["paper", "small"],
        default="paper",
        help="paper: policy (256,256,256), critic (512,512,256); small: (64,64) and (128,128)",
    )
    parser.add_argument("--train-freq", type=int, default=8, help="env steps per gradient step (paper: 8)")
    parser.add_argument("--v-max", type=float, default=None, help="top of the critic support (default 100 = 1 / (1 - gamma))")
    parser.add_argument(
        "--export-only",
        action="store_true",
        help="no training: evaluate the run's best and latest models and write OUT/TASK.zip/json",
    )
    parser.add_argument(
        "--slim",
        action="store_true",
        help="ship only what a Teacher needs (data and the actor's weights): no critic, no optimizers",
    )
    parser.add_argument("--resume", action="store_true", help="continue from the latest checkpoint in the run folder")
    parser.add_argument(
        "--buffer",
        choices=["latest", "all", "none"],
        default="latest",
        help="replay buffer saved beside the checkpoints, for --resume: latest (default; the older file is deleted "
        "once the newer one is written; ~650 MB for the humanoid's 1M capacity), all, or none (a resume refills it)",
    )
    parser.add_argument("--preset", default=None, help="a MOMPO preset (mompo_sb3.presets.PRESETS), e.g. small-budget")
    parser.add_argument("--run-name", default=None, help="run folder name (default NAME-sSEED, NAME = --name or TASK)")
    parser.add_argument(
        "--algo",
        choices=["mompo", "sac"],
        default="mompo",
        help="mompo (default), or SB3's SAC with its defaults and learning_starts=1000",
    )
    parser.add_argument(
        "--action-repeat",
        type=int,
        default=None,
        metavar="K",
        help="hold each action for K control steps (the suite's action_repeat); default: the preset's, else 1. "
        "--steps, --eval-freq and --checkpoint-freq then count control steps",
    )
    parser.add_argument(
        "--train-env",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an env keyword for the training env only, VALUE as JSON (e.g. --train-env start_on_line=0.5 for the "
        "line tasks); evaluations run on the task as registered (with the preset's options)",
    )
    parser.add_argument("--name", default=None, help="the teacher's file name in OUT, without .zip (default TASK)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a MOMPO keyword over the preset's, VALUE as JSON (e.g. --set learning_rate=3e-4 --set n_steps=3); "
        "with --preset, or a SAC keyword with --algo sac (e.g. --set target_entropy=0.0)",
    )
    args = parser.parse_args(argv)
    try:
        set_overrides = parse_overrides(args.set)
    except ValueError as err:
        parser.error(str(err))
    try:
        train_env_kwargs = parse_overrides(args.train_env, what="--train-env", keyword="an env keyword")
    except ValueError as err:
        parser.error(str(err))
    if set_overrides and args.preset is None and args.algo != "sac":
        parser.error("--set needs --preset (or --algo sac)")
    if args.algo == "sac":
        mompo_only = ("preset", "bf16", "fast", "v_max", "train_freq", "net_arch")
        given = ["--" + dest.replace("_", "-") for dest in mompo_only if getattr(args, dest) != parser.get_default(dest)]
        if given:
            parser.error(f"--algo sac trains SB3's SAC with its defaults; these options are MOMPO's: {', '.join(given)}")
    if args.name is not None and (not args.name or "/" in args.name or args.name.startswith(".")):
        parser.error(f"--name must be a plain file name, got {args.name!r}")
    algo_class: type[OffPolicyAlgorithm] = SAC if args.algo == "sac" else MOMPO
    preset_class = None if args.preset is None else get_preset(args.preset).algorithm_class()
    if args.algo != "sac" and preset_class is not None:  # the preset's class: MOMPO or SACWithTeachers
        algo_class = preset_class
    name = args.name or args.task

    env_id = f"mompo/{args.task}-v0"
    if env_id not in gym.registry:
        parser.error(f"unknown task {args.task!r}; known: {sorted(k[6:-3] for k in mompo_envs.ENV_IDS)}")
    th.set_num_threads(args.threads)
    try:
        env_kwargs = preset_env_kwargs(args.preset)
    except ValueError as err:
        parser.error(str(err))
    if args.action_repeat is not None:
        try:  # the env's own check, before anything is written
            env_kwargs["action_repeat"] = check_action_repeat(args.action_repeat, "--action-repeat")
        except ValueError as err:
            parser.error(str(err))
    repeat = int(env_kwargs.get("action_repeat", 1))
    run_dir = args.runs / (args.run_name or f"{name}-s{args.seed}")
    run_dir.mkdir(parents=True, exist_ok=True)
    args.out.mkdir(parents=True, exist_ok=True)
    command = "python -m mompo_teachers.train " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])
    )
    command_file = run_dir / "command.txt"
    if not args.export_only:
        with open(command_file, "a") as f:
            f.write(command + "\n")
    try:
        env = Monitor(gym.make(env_id, **env_kwargs, **train_env_kwargs))
    except (TypeError, ValueError) as err:  # the env's own message names the keyword and what it allows
        parser.error(f"--train-env: {err}")
    checkpoints = sorted((run_dir / "checkpoints").glob("teacher_*_steps.zip"), key=lambda p: int(p.stem.split("_")[1]))
    if (args.resume or args.export_only) and checkpoints:
        flag = "--export-only" if args.export_only else "--resume"
        latest, model = load_latest_checkpoint(checkpoints, algo_class, env, parser, flag)
        buffer = BufferCheckpoint.buffer_of(latest)
        if buffer.exists() and not args.export_only:
            try:
                model.load_replay_buffer(buffer)
            except Exception as err:  # a truncated or foreign pickle: say which file, and what to do
                parser.error(
                    f"--resume: cannot read the replay buffer {buffer} ({type(err).__name__}: {err}); "
                    "move it away to resume from the model alone (the buffer is then refilled)"
                )
        elif not args.export_only:  # the model alone: refill the buffer, with its own policy, before training again
            older = [c for c in checkpoints[: checkpoints.index(latest)] if BufferCheckpoint.buffer_of(c).exists()]
            if older:  # a run stopped while it wrote the newest buffer: say that the older one is there
                print(
                    f"--resume: {latest.name} has no replay buffer beside it, {older[-1].name} has one "
                    f"({BufferCheckpoint.buffer_of(older[-1]).name}); resuming from {latest.name} with a refilled "
                    f"buffer (move {latest.name} away to resume from {older[-1].name} and its buffer instead)",
                    file=sys.stderr,
                )
            model.learning_starts = model.num_timesteps + 5000
            if hasattr(model, "warmup_actions"):  # MOMPO (SB3's SAC would refill with uniform random actions)
                model.warmup_actions = "policy"
        print(f"resumed from {latest} at {model.num_timesteps} steps")
    elif args.algo == "sac":
        try:
            model = SAC("MlpPolicy", env, seed=args.seed, **{"learning_starts": 1000, **set_overrides})
        except TypeError as err:
            parser.error(f"--set: {err}")
    elif args.preset is not None:
        overrides = dict(set_overrides)
        if args.v_max is not None:
            overrides["policy_kwargs"] = {**overrides.get("policy_kwargs", {}), "v_max": args.v_max}
        if args.train_freq != parser.get_default("train_freq"):
            overrides["train_freq"] = args.train_freq
        try:
            assert preset_class is not None
            model = preset_class.preset(args.preset, "MlpPolicy", env, seed=args.seed, **overrides)
        except TypeError as err:  # a keyword the preset's class does not take
            parser.error(f"--preset {args.preset} builds {algo_class.__name__}: {err}")
    else:
        hyper = default_hyperparameters(args.task)
        if args.v_max is not None:
            hyper["policy_kwargs"]["v_max"] = args.v_max
        if args.net_arch == "small":
            hyper["policy_kwargs"]["net_arch"] = dict(pi=[64, 64], qf=[128, 128])
        model = MOMPO("MlpPolicy", env, seed=args.seed, bf16="target" if args.bf16 else False, compile="target" if args.bf16 else "none",
                      train_freq=args.train_freq, **hyper)  # fmt: skip
    if args.fast:  # runtime options only (built lazily at the next update), so a resumed model takes them too
        for part, request in bf16_requests(FAST_OPTIONS["bf16"]).items():  # "auto": bf16 where this machine has it
            setattr(model, f"bf16_{part}_request", request)
            setattr(model, f"bf16_{part}", resolve_bf16(request, model.device, f"bf16_{part}"))
        setattr(model, "compile", FAST_OPTIONS["compile"])  # noqa: B010  (any MOMPO-family model)
    if not args.export_only:  # (an export must not overwrite the run's progress.csv, nor a resumed run)
        log_dir = run_dir / f"resumed_at_{model.num_timesteps}" if args.resume and checkpoints else run_dir
        model.set_logger(configure(str(log_dir), ["csv", "stdout"] if sys.stdout.isatty() else ["csv"]))
    eval_env = Monitor(gym.make(env_id, **env_kwargs))
    start = time.time()
    callbacks = [
        EvalCallback(
            eval_env,
            n_eval_episodes=5,
            eval_freq=max(args.eval_freq // repeat, 1),
            best_model_save_path=str(run_dir),
            log_path=str(run_dir),
            deterministic=True,
            verbose=0,
        ),  # fmt: skip
        BufferCheckpoint(
            max(args.checkpoint_freq // repeat, 1),
            str(run_dir / "checkpoints"),
            name_prefix="teacher",
            keep_buffers=args.buffer,
        ),  # fmt: skip
    ]
    previous_wall = 0.0  # wall clock of the run before a --resume (from its eval.csv; preset runs)
    if args.preset is not None:  # its own evaluation log (control steps, wall clock, critic check) replaces EvalCallback
        eval_csv = run_dir / "eval.csv"
        if args.resume and eval_csv.exists():
            lines = eval_csv.read_text().strip().splitlines()
            previous_wall = float(lines[-1].split(",")[3]) if len(lines) > 1 else 0.0
        callbacks[0] = EvalLog(env_id, env_kwargs, eval_csv, args.eval_freq, args.eval_episodes, args.seed, start,
                               previous_wall)  # fmt: skip
    if args.export_only:
        if not checkpoints:
            parser.error(f"--export-only: no checkpoint in {run_dir / 'checkpoints'}")
        # the model is the newest readable checkpoint, loaded above
    else:
        remaining = max(args.steps // repeat - model.num_timesteps, 0)
        model.learn(remaining, callback=callbacks, reset_num_timesteps=not args.resume, progress_bar=False)
        model.save(run_dir / "final_model")
    elapsed = time.time() - start
    best_path = run_dir / "best_model.zip"
    candidates = {"final": model}
    if best_path.exists():
        candidates["best"] = algo_class.load(best_path, env=env)
    results = {label: evaluate(m, env_id, args.eval_episodes, args.seed, env_kwargs) for label, m in candidates.items()}
    chosen = max(results, key=lambda label: results[label]["return_mean"])
    candidates[chosen].save(args.out / f"{name}.zip")
    if args.slim:
        slim_teacher_zip(args.out / f"{name}.zip")
    record = {
        "task": args.task,
        "algo": args.algo,
        "env_id": env_id,
        "command": command_file.read_text().strip().splitlines()[-1] if command_file.exists() else command,
        "export_command": command if args.export_only else None,
        "seed": args.seed,
        "steps": int(model.num_timesteps) * repeat,
        "agent_steps": int(model.num_timesteps),
        "updates": int(model._n_updates),
        "preset": args.preset,
        "env_kwargs": env_kwargs,
        "train_env_kwargs": train_env_kwargs,
        "chosen": chosen,
        # the chosen model's own steps ("best" may come from an earlier evaluation than the run's end)
        "chosen_steps": int(candidates[chosen].num_timesteps) * repeat,
        "chosen_agent_steps": int(candidates[chosen].num_timesteps),
        "chosen_updates": int(candidates[chosen]._n_updates),
        "evaluation": results[chosen],
        "all_evaluations": results,
        "wall_clock_s": round(elapsed, 1),  # this invocation's
        "wall_clock_total_s": round(previous_wall + elapsed, 1),  # with the run's time before a --resume
        "threads": args.threads,
        "net_arch": model.policy.net_arch,
        "train_freq": int(getattr(model.train_freq, "frequency", 0)),  # SB3 converts it to a TrainFreq at setup
        "gradient_steps": int(model.gradient_steps),
    }
    if isinstance(model, MOMPO):
        record.update({
            "bf16_target": bool(model.bf16_target),
            "bf16_critic": bool(getattr(model, "bf16_critic", False)),
            "compile": str(model.compile),
            "critic_encoder": getattr(model.policy, "critic_encoder", None),
            "normalize_observations": bool(getattr(model.policy, "normalize_observations", False)),
            "n_atoms": int(model.n_atoms),
            "v_max": float(model.v_max),
        })  # fmt: skip
    elif isinstance(model, SAC):
        record["ent_coef"] = float(model.log_ent_coef.detach().exp()) if model.log_ent_coef is not None else model.ent_coef
    (args.out / f"{name}.json").write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record, indent=2))
    return record


if __name__ == "__main__":
    main()
