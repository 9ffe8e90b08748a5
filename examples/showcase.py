"""Render every task of the suite with random actions: a contact sheet (PNG) and a GIF each.

    python examples/showcase.py --out docs/showcase --frames 8 --gif-steps 120

A newcomer's first look at the tasks. Rendering is headless (``MUJOCO_GL=egl`` is chosen
when no display exists).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium as gym
import numpy as np

import mompo_envs
from mompo_sb3 import cli


@dataclasses.dataclass
class Args:
    out: Path = Path("outputs/showcase")  # folder for the PNGs and GIFs
    frames: int = 8  # frames per contact sheet
    gif_steps: int = 120  # env steps recorded in each GIF (0: no GIF)
    width: int = 240
    height: int = 180
    seed: int = 0


def parse_args(argv: list[str] | None = None) -> Args:
    return cli.parse_args(Args, __doc__, argv)


def record(env_id: str, args: Args) -> list[np.ndarray]:
    env = gym.make(env_id, render_mode="rgb_array", width=args.width, height=args.height)
    env.reset(seed=args.seed)
    env.action_space.seed(args.seed)
    frames = [env.render()]
    for _ in range(max(args.gif_steps, args.frames * 10)):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        frames.append(env.render())
        if terminated or truncated:
            env.reset()
    env.close()
    return frames


def main() -> None:
    args = parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    import imageio.v2 as imageio

    for env_id in mompo_envs.ENV_IDS:
        frames = record(env_id, args)
        picks = np.linspace(0, len(frames) - 1, args.frames).astype(int)
        sheet = np.concatenate([frames[i] for i in picks], axis=1)
        name = env_id.split("/")[1]
        imageio.imwrite(args.out / f"{name}.png", sheet)
        if args.gif_steps:
            fps = gym.spec(env_id).make().unwrapped.metadata["render_fps"]
            imageio.mimsave(args.out / f"{name}.gif", frames[: args.gif_steps : 2], duration=2000 / fps, loop=0)
        print(f"{env_id:<48} -> {args.out / name}.png ({len(frames)} frames)")


if __name__ == "__main__":
    main()
