"""Env steps/s of our environments against dm_control's own suite environment, in one process.

Both run the same task with uniform random actions (drawn beforehand, so the RNG is not
timed) for ``--steps`` steps including resets (every 1000 steps). Ours is made with
``gymnasium.make`` and its default wrappers (TimeLimit, OrderEnforcing, PassiveEnvChecker).
The two are timed in alternating rounds and the median per-round rate is reported.

    python benchmarks/env_throughput.py --steps 20000 --rounds 5
"""

from __future__ import annotations

import dataclasses
import statistics
import time

import gymnasium as gym
import numpy as np
from dm_control import suite

import mompo_envs  # noqa: F401  (registers the ids)
from mompo_sb3 import cli

TASKS = {
    "humanoid": ("mompo/humanoid-stand-v0", "humanoid", "stand", 1.25),
    "point_mass": ("mompo/point_mass-origin-v0", "point_mass", "easy", 2.0),
}


def time_ours(env_id: str, actions: np.ndarray) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return len(actions) / elapsed


def time_dm_control(domain: str, task: str, actions: np.ndarray) -> float:
    env = suite.load(domain, task, task_kwargs={"random": 0})
    env.reset()
    start = time.perf_counter()
    for action in actions:
        if env.step(action).last():
            env.reset()
    elapsed = time.perf_counter() - start
    return len(actions) / elapsed


@dataclasses.dataclass
class Args:
    steps: int = dataclasses.field(default=20_000, metadata={"help": "env steps per round (>= 5000)"})
    rounds: int = dataclasses.field(default=5, metadata={"help": "alternating timing rounds per env"})
    tasks: list[str] = dataclasses.field(default_factory=lambda: list(TASKS), metadata={"choices": list(TASKS)})


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    if args.steps < 5000:
        raise SystemExit(f"--steps must be >= 5000, got {args.steps}")
    rng = np.random.default_rng(0)
    ok = True
    print(f"{'task':<12}{'ours steps/s':>14}{'dm_control':>14}{'ratio':>8}{'target':>8}")
    for name in args.tasks:
        env_id, domain, task, target = TASKS[name]
        n_act = gym.make(env_id).action_space.shape[0]
        actions = rng.uniform(-1.0, 1.0, size=(args.steps, n_act))
        ours, theirs = [], []
        for _ in range(args.rounds):
            ours.append(time_ours(env_id, actions))
            theirs.append(time_dm_control(domain, task, actions))
        ours_rate, their_rate = statistics.median(ours), statistics.median(theirs)
        ratio = ours_rate / their_rate
        ok &= ratio >= target
        print(f"{name:<12}{ours_rate:>14,.0f}{their_rate:>14,.0f}{ratio:>7.2f}x{target:>7.2f}x")
    print("all targets met" if ok else "TARGET MISSED")


if __name__ == "__main__":
    main()
