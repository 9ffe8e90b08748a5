"""Compose two shipped teachers (go to the line x = 0, go to the line y = 0) into a policy for
the origin, as in the paper's point-mass figure: MO-MPO with one KL objective per teacher and
a very small bound for the (0, 0) task reward.

    python examples/compose_point_mass.py                     # ~5 minutes on 2 cores
    python examples/compose_point_mass.py --steps 30000 --seeds 5

Writes ``--out``/trajectories.png (each teacher's trajectories beside the composed policy's,
one panel per seed), ``--out``/results.csv and prints the composed policy's final distance to
the origin.
"""

from __future__ import annotations

import csv
import dataclasses
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th

import mompo_envs  # noqa: F401  (registers the tasks)
import mompo_teachers
from mompo_sb3 import MOMPO, cli


@dataclasses.dataclass
class Args:
    steps: int = 12_000  # env steps of training per seed
    seeds: int = 3  # independent composed policies
    task_epsilon: float = 0.01  # KL bound of the (0, 0) task reward: 10x below the teachers', they lead
    teacher_epsilon: float = 0.1  # KL bound of each teacher
    starts: int = 6  # start positions drawn for the trajectory plots
    out: Path = Path("outputs/compose_point_mass")
    threads: int = 2  # torch threads


def parse_args(argv: list[str] | None = None) -> Args:
    return cli.parse_args(Args, __doc__, argv)


def rollout(policy, env: gym.Env, seed: int) -> tuple[np.ndarray, float]:
    """Deterministic trajectory (positions [T, 2]) and final distance to the origin."""
    obs, _ = env.reset(seed=seed)
    positions = [obs[:2].copy()]
    done = False
    while not done:
        action = policy(obs)
        obs, _, terminated, truncated, _ = env.step(action)
        positions.append(obs[:2].copy())
        done = terminated or truncated
    return np.asarray(positions), float(np.linalg.norm(obs[:2]))


def teacher_policy(teacher):
    return teacher.deterministic_action


def model_policy(model):
    return lambda obs: model.predict(obs, deterministic=True)[0]


def main() -> None:
    args = parse_args()
    th.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    env_id = "mompo/point_mass-origin-v0"
    teacher_paths = {"line_x": mompo_teachers.path("point_mass-line-x"), "line_y": mompo_teachers.path("point_mass-line-y")}
    start_seeds = list(range(1000, 1000 + args.starts))
    rows, composed = [], {}
    started = time.time()
    for seed in range(args.seeds):
        # Seeding: MOMPO seeds torch, numpy and the env from `seed`.
        model = MOMPO(
            "MlpPolicy", env_id, seed=seed, epsilon=args.task_epsilon, teachers=teacher_paths,
            teacher_epsilon=args.teacher_epsilon, v_min=0.0, v_max=100.0, train_freq=1, learning_starts=1000,
            policy_kwargs=dict(net_arch=dict(pi=[64, 64], qf=[128, 128])), target_update_period=100,
        )  # fmt: skip
        print(f"seed {seed}: training the composed policy for {args.steps} steps")
        model.learn(args.steps, progress_bar=True)
        composed[seed] = model
        env = gym.make(env_id)
        for start in start_seeds:
            _, distance = rollout(model_policy(model), env, start)
            rows.append({"policy": "composed", "seed": seed, "start": start, "final_distance": distance})
    elapsed = time.time() - started

    teachers = {name: mompo_teachers.load(f"point_mass-{name.replace('_', '-')}") for name in teacher_paths}
    env = gym.make(env_id)
    trajectories = {name: [rollout(teacher_policy(t), env, s)[0] for s in start_seeds] for name, t in teachers.items()}
    for name, teacher in teachers.items():
        for start in start_seeds:
            _, distance = rollout(teacher_policy(teacher), env, start)
            rows.append({"policy": f"teacher_{name}", "seed": "", "start": start, "final_distance": distance})
    with open(args.out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["policy", "seed", "start", "final_distance"])
        writer.writeheader()
        writer.writerows(rows)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = 2 + args.seeds
    fig, axes = plt.subplots(1, panels, figsize=(3.2 * panels, 3.4), sharex=True, sharey=True)
    titles = ["teacher: x = 0", "teacher: y = 0"] + [f"composed, seed {s}" for s in range(args.seeds)]
    sets = [trajectories["line_x"], trajectories["line_y"]] + [
        [rollout(model_policy(composed[s]), env, start)[0] for start in start_seeds] for s in range(args.seeds)
    ]
    for ax, title, paths in zip(axes, titles, sets, strict=True):
        for p in paths:
            ax.plot(p[:, 0], p[:, 1], lw=1.2)
            ax.plot(p[0, 0], p[0, 1], "o", ms=3, color="k")
        ax.plot(0, 0, "r*", ms=10)
        ax.set_title(title, fontsize=9)
        ax.set_xlim(-0.31, 0.31)
        ax.set_ylim(-0.31, 0.31)
        ax.set_aspect("equal")
        ax.axhline(0, color="0.85", lw=0.5)
        ax.axvline(0, color="0.85", lw=0.5)
    fig.suptitle(f"point_mass: composing the x = 0 and y = 0 teachers ({args.steps} steps per seed)", fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out / "trajectories.png", dpi=120)

    composed_d = np.array([r["final_distance"] for r in rows if r["policy"] == "composed"])
    print(f"\ntraining time {elapsed:.0f} s for {args.seeds} seeds x {args.steps} steps")
    for name in ("line_x", "line_y"):
        d = np.array([r["final_distance"] for r in rows if r["policy"] == f"teacher_{name}"])
        print(f"teacher {name}: final distance to the origin {d.mean():.3f} +- {d.std():.3f} m")
    print(f"composed policy: final distance to the origin {composed_d.mean():.3f} +- {composed_d.std():.3f} m "
          f"(median {np.median(composed_d):.3f}; {np.mean(composed_d <= 0.015):.0%} of episodes within the 0.015 m target)")  # fmt: skip
    print(f"wrote {args.out / 'trajectories.png'} and {args.out / 'results.csv'}")


if __name__ == "__main__":
    main()
