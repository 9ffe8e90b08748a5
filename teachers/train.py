"""Train a teacher policy with MOMPO, evaluate it and save it.

    python -m mompo_teachers.train point_mass-line-x --steps 100000 --seed 0
    python -m mompo_teachers.train humanoid-stand --steps 3000000 --seed 0 --fast &   # hours

TASK is a suite id without the ``mompo/`` prefix and ``-v0`` suffix. Writes
``runs/TASK-sSEED/`` (progress.csv, evaluations, checkpoints with replay buffer for
``--resume``) and, at the end, ``OUT/TASK.zip`` (the best evaluated model) with
``OUT/TASK.json`` (command, seed, steps, evaluation figures).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.monitor import Monitor

import mompo_envs  # noqa: F401
from mompo_sb3 import MOMPO
from mompo_sb3.runtime import FAST_OPTIONS


def evaluate(model: MOMPO, env_id: str, episodes: int, seed: int) -> dict:
    """Deterministic evaluation: returns, and for point_mass the fraction ending within the target."""
    env = gym.make(env_id)
    returns, final_distances, lengths = [], [], []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + 10_000 + episode)
        total, done, info, steps = 0.0, False, {}, 0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            steps += 1
            done = terminated or truncated
        returns.append(total)
        lengths.append(steps)
        if "distance" in info:
            final_distances.append(float(info["distance"]))
    result = {
        "episodes": episodes,
        "return_mean": float(np.mean(returns)),
        "return_std": float(np.std(returns)),
        "episode_length_mean": float(np.mean(lengths)),
    }
    if final_distances:
        target = env.unwrapped.target_size
        result["final_distance_mean"] = float(np.mean(final_distances))
        result["fraction_within_target"] = float(np.mean(np.asarray(final_distances) <= target))
        result["target_size"] = target
    return result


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
    actor = {k: v for k, v in state.items() if k.startswith(("actor.", "actor_features_extractor."))}
    buffer = io.BytesIO()
    th.save(actor, buffer)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("data", data)
        archive.writestr("policy.pth", buffer.getvalue())
        archive.writestr("_stable_baselines3_version", version)


def default_hyperparameters(task: str) -> dict:
    """The paper's settings; the critic support follows the [0, 1] rewards (v_max = 1 / (1 - gamma))."""
    return dict(v_min=0.0, v_max=100.0)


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
    args = parser.parse_args(argv)

    env_id = f"mompo/{args.task}-v0"
    if env_id not in gym.registry:
        parser.error(f"unknown task {args.task!r}; known: {sorted(k[6:-3] for k in mompo_envs.ENV_IDS)}")
    th.set_num_threads(args.threads)
    run_dir = args.runs / f"{args.task}-s{args.seed}"
    run_dir.mkdir(parents=True, exist_ok=True)
    args.out.mkdir(parents=True, exist_ok=True)
    command = "python -m mompo_teachers.train " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])
    )
    command_file = run_dir / "command.txt"
    if not args.export_only:
        with open(command_file, "a") as f:
            f.write(command + "\n")
    env = Monitor(gym.make(env_id))
    checkpoints = sorted((run_dir / "checkpoints").glob("teacher_*_steps.zip"), key=lambda p: int(p.stem.split("_")[1]))
    if (args.resume or args.export_only) and checkpoints:
        latest = checkpoints[-1]
        model = MOMPO.load(latest, env=env)
        buffer = latest.with_name(latest.stem.replace("teacher_", "teacher_replay_buffer_") + ".pkl")
        if buffer.exists() and not args.export_only:
            model.load_replay_buffer(buffer)
        print(f"resumed from {latest} at {model.num_timesteps} steps")
    else:
        hyper = default_hyperparameters(args.task)
        if args.v_max is not None:
            hyper["v_max"] = args.v_max
        if args.net_arch == "small":
            hyper["policy_kwargs"] = dict(net_arch=dict(pi=[64, 64], qf=[128, 128]))
        model = MOMPO("MlpPolicy", env, seed=args.seed, bf16_target=args.bf16, compile_target=args.bf16,
                      train_freq=args.train_freq, **hyper)  # fmt: skip
    if args.fast:  # runtime options only (built lazily at the next update), so a resumed model takes them too
        for option, value in FAST_OPTIONS.items():
            setattr(model, option, value)
    if not args.export_only:  # (an export must not overwrite the run's progress.csv, nor a resumed run)
        log_dir = run_dir / f"resumed_at_{model.num_timesteps}" if args.resume and checkpoints else run_dir
        model.set_logger(configure(str(log_dir), ["csv", "stdout"] if sys.stdout.isatty() else ["csv"]))
    eval_env = Monitor(gym.make(env_id))
    callbacks = [
        EvalCallback(
            eval_env,
            n_eval_episodes=5,
            eval_freq=args.eval_freq,
            best_model_save_path=str(run_dir),
            log_path=str(run_dir),
            deterministic=True,
            verbose=0,
        ),  # fmt: skip
        CheckpointCallback(
            args.checkpoint_freq, str(run_dir / "checkpoints"), name_prefix="teacher", save_replay_buffer=True
        ),  # fmt: skip
    ]
    start = time.time()
    if args.export_only:
        if not checkpoints:
            parser.error(f"--export-only: no checkpoint in {run_dir / 'checkpoints'}")
        model = MOMPO.load(checkpoints[-1], env=env)
    else:
        remaining = max(args.steps - model.num_timesteps, 0)
        model.learn(remaining, callback=callbacks, reset_num_timesteps=not args.resume, progress_bar=False)
        model.save(run_dir / "final_model")
    elapsed = time.time() - start
    best_path = run_dir / "best_model.zip"
    candidates = {"final": model}
    if best_path.exists():
        candidates["best"] = MOMPO.load(best_path, env=env)
    results = {name: evaluate(m, env_id, args.eval_episodes, args.seed) for name, m in candidates.items()}
    chosen = max(results, key=lambda name: results[name]["return_mean"])
    candidates[chosen].save(args.out / f"{args.task}.zip")
    if args.slim:
        slim_teacher_zip(args.out / f"{args.task}.zip")
    record = {
        "task": args.task,
        "env_id": env_id,
        "command": command_file.read_text().strip().splitlines()[-1] if command_file.exists() else command,
        "export_command": command if args.export_only else None,
        "seed": args.seed,
        "steps": int(model.num_timesteps),
        "chosen": chosen,
        "evaluation": results[chosen],
        "all_evaluations": results,
        "wall_clock_s": round(elapsed, 1),
        "threads": args.threads,
        "bf16_target": bool(model.bf16_target),
        "bf16_critic": bool(getattr(model, "bf16_critic", False)),
        "compile_update": bool(getattr(model, "compile_update", False)),
        "net_arch": args.net_arch,
        "train_freq": args.train_freq,
        "v_max": float(model.v_max),
    }
    (args.out / f"{args.task}.json").write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record, indent=2))
    return record


if __name__ == "__main__":
    main()
