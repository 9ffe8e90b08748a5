"""Evaluate a shipped teacher (or any teacher zip) over deterministic episodes, from the zip alone.

    MUJOCO_GL=egl python examples/evaluate_teacher.py --teacher humanoid-walk-upright-terminating \
        --episodes 20 --first-seed 50000

The policy acts with its deterministic action (the Gaussian's mean, tanh'd for a squashed one),
in the env it was trained in: ``--action-repeat`` defaults to the shipped teacher's training
repeat (its JSON), else 1; ``--env-kwargs`` sets the env's other options (a JSON object, e.g.
``'{"stand_margin": 0, "upright_margin": 0}'`` for the sparse stand reward). Episodes start from
``reset(seed=first_seed + i)``. Prints one JSON line.
"""

from __future__ import annotations

import dataclasses
import json

import gymnasium as gym
import numpy as np
import torch as th

import mompo_envs
import mompo_teachers
from mompo_sb3 import Teacher, cli


@dataclasses.dataclass
class Args:
    teacher: str = dataclasses.field(default="", metadata={"help": "a shipped teacher's name"})
    path: str = dataclasses.field(default="", metadata={"help": "or a teacher/model zip (then --env)"})
    env: str = dataclasses.field(default="", metadata={"help": "suite id (default: mompo/<teacher>-v0)"})
    episodes: int = 10
    first_seed: int = 10_000
    action_repeat: int = dataclasses.field(default=0, metadata={"help": "0: the shipped teacher's training repeat, else 1"})
    threads: int = 1
    env_kwargs: str = dataclasses.field(default="{}", metadata={"help": "the env's options as a JSON object"})


def main(argv: list[str] | None = None) -> dict:
    args = cli.parse_args(Args, __doc__, argv)
    if bool(args.teacher) == bool(args.path):
        raise SystemExit("give one of --teacher NAME or --path FILE")
    if args.episodes < 1:
        raise SystemExit(f"--episodes must be >= 1, got {args.episodes}")
    try:
        env_kwargs = json.loads(args.env_kwargs)
    except json.JSONDecodeError as err:
        raise SystemExit(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r} ({err})") from None
    if not isinstance(env_kwargs, dict) or "action_repeat" in env_kwargs:
        raise SystemExit(
            f"--env-kwargs must be a JSON object without action_repeat (see --action-repeat), got {args.env_kwargs!r}"
        )
    th.set_num_threads(args.threads)
    teacher = mompo_teachers.load(args.teacher) if args.teacher else Teacher.load(args.path)
    repeat = args.action_repeat or (mompo_teachers.action_repeat(args.teacher) if args.teacher else 1)
    repeat = mompo_envs.check_action_repeat(repeat, "--action-repeat")
    env_id = args.env or f"mompo/{args.teacher}-v0"
    if env_id not in gym.registry:
        raise SystemExit(f"unknown env {env_id!r}; pass --env, one of {sorted(mompo_envs.ENV_IDS)}")
    env = gym.make(env_id, action_repeat=repeat, **env_kwargs)
    teacher.check_spaces(env.observation_space, env.action_space)
    returns, lengths = [], []
    for episode in range(args.episodes):
        obs, _ = env.reset(seed=args.first_seed + episode)
        total, steps, done = 0.0, 0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(teacher.deterministic_action(obs))
            total, steps, done = total + float(reward), steps + 1, terminated or truncated
        returns.append(total)
        lengths.append(steps)
    result = {"env": env_id, "action_repeat": repeat, "env_kwargs": env_kwargs, "episodes": args.episodes, "first_seed": args.first_seed,
              "return_mean": round(float(np.mean(returns)), 1), "return_std": round(float(np.std(returns)), 1),
              "episode_length_mean": float(np.mean(lengths))}  # fmt: skip
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
