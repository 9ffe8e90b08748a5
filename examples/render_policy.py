"""Render a saved policy (a shipped teacher, a teacher zip or a MOMPO model) on a suite task, headless.

    MUJOCO_GL=egl python examples/render_policy.py --teacher humanoid-stand --seconds 10
    MUJOCO_GL=egl python examples/render_policy.py --path runs/x/best_model.zip --env mompo/humanoid-walk-v0

Writes ``OUT/NAME.mp4`` (``--seconds`` of the deterministic policy: the Gaussian's mean, at the
env's real-time frame rate) and ``OUT/NAME.png``, a strip of ``--frames`` evenly spaced frames,
and prints the episode's return. Files are read with :meth:`mompo_sb3.Teacher.load` (no
unpickling), so any SB3 Gaussian policy zip works; the env runs with ``action_repeat=1``
(each control step is rendered).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th

import mompo_envs  # noqa: F401  (registers the tasks; sets MUJOCO_GL=egl when headless)
import mompo_teachers
from mompo_sb3 import Teacher, cli


@dataclasses.dataclass
class Args:
    teacher: str = dataclasses.field(default="", metadata={"help": "a shipped teacher name (mompo_teachers.available())"})
    path: str = dataclasses.field(default="", metadata={"help": "or the path of a model/teacher zip"})
    env: str = dataclasses.field(default="", metadata={"help": "suite id (default: mompo/<teacher>-v0)"})
    seconds: float = 10.0
    frames: int = 8
    width: int = 320
    height: int = 240
    seed: int = 0
    out: Path = Path("outputs/videos")


def render(teacher: Teacher, env_id: str, args: Args) -> tuple[list[np.ndarray], float]:
    env = gym.make(env_id, render_mode="rgb_array", width=args.width, height=args.height)
    teacher.check_spaces(env.observation_space, env.action_space)
    fps = env.metadata["render_fps"]
    obs, _ = env.reset(seed=args.seed)
    frames, total = [env.render()], 0.0
    for _ in range(int(round(args.seconds * fps))):
        with th.no_grad():
            mean, _ = teacher.distribution(th.as_tensor(obs[None], dtype=th.float32))
            if teacher.kind == "sac":
                mean = th.tanh(mean)
            action = mean[0].numpy()
        if teacher.kind != "gaussian":  # policy units [-1, 1] -> env units
            low, high = env.action_space.low, env.action_space.high
            action = low + 0.5 * (action + 1.0) * (high - low)
        obs, reward, terminated, truncated, _ = env.step(action.astype(np.float32))
        total += float(reward)
        frames.append(env.render())
        if terminated or truncated:
            break
    env.close()
    return frames, total


def main(argv: list[str] | None = None) -> dict:
    args = cli.parse_args(Args, __doc__, argv)
    if bool(args.teacher) == bool(args.path):
        raise SystemExit("give exactly one of --teacher NAME or --path FILE")
    teacher = mompo_teachers.load(args.teacher) if args.teacher else Teacher.load(args.path)
    name = args.teacher or Path(args.path).stem
    env_id = args.env or f"mompo/{args.teacher}-v0"
    if env_id not in gym.registry:
        raise SystemExit(f"unknown env {env_id!r}; pass --env, one of {sorted(mompo_envs.ENV_IDS)}")
    import imageio.v2 as imageio

    frames, total = render(teacher, env_id, args)
    args.out.mkdir(parents=True, exist_ok=True)
    fps = gym.make(env_id).metadata["render_fps"]
    video = args.out / f"{name}.mp4"
    imageio.mimwrite(video, frames, fps=fps, macro_block_size=8)
    picks = np.linspace(0, len(frames) - 1, args.frames).round().astype(int)
    strip = args.out / f"{name}.png"
    imageio.imwrite(strip, np.concatenate([frames[i] for i in picks], axis=1))
    result = {"env": env_id, "video": str(video), "strip": str(strip), "steps": len(frames) - 1, "return": round(total, 1)}
    print(result)
    return result


if __name__ == "__main__":
    main()
