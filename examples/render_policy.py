"""Render saved policies (shipped teachers, teacher zips or MOMPO models) on a suite task, headless.

    MUJOCO_GL=egl python examples/render_policy.py --teacher humanoid-stand --seconds 10
    MUJOCO_GL=egl python examples/render_policy.py --path runs/x/best_model.zip --env mompo/humanoid-walk-v0
    MUJOCO_GL=egl python examples/render_policy.py --env mompo/point_mass-origin-v0 \
        --teacher point_mass-line-x point_mass-line-y --path outputs/.../model.zip --name composed

Several policies (``--teacher`` and ``--path`` take lists) are rendered side by side, in that
order, from the same start, into one clip.

Writes ``OUT/NAME.mp4`` (``--seconds`` of the deterministic policy: the Gaussian's mean, at the
env's real-time frame rate) and ``OUT/NAME.png``, a strip of ``--frames`` evenly spaced frames,
and prints the episode's return. Files are read with :meth:`mompo_sb3.Teacher.load` (no
unpickling), so any SB3 Gaussian policy zip works; the env runs with ``action_repeat=1``
(each control step is rendered) and the policy decides every ``--action-repeat`` control steps,
holding its action in between, as in training (default: the first shipped teacher's training
repeat, from its JSON; else 1).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium as gym
import numpy as np

import mompo_envs  # noqa: F401  (registers the tasks; sets MUJOCO_GL=egl when headless)
import mompo_teachers
from mompo_sb3 import Teacher, cli


@dataclasses.dataclass
class Args:
    teacher: list[str] = dataclasses.field(
        default_factory=list, metadata={"help": "shipped teacher names (mompo_teachers.available())"}
    )
    path: list[str] = dataclasses.field(default_factory=list, metadata={"help": "and/or paths of model/teacher zips"})
    env: str = dataclasses.field(default="", metadata={"help": "suite id (default: mompo/<first teacher>-v0)"})
    name: str = dataclasses.field(default="", metadata={"help": "output file name (default: the policies' names)"})
    seconds: float = 10.0
    action_repeat: int = dataclasses.field(
        default=0, metadata={"help": "control steps per decision (0: the first shipped teacher's training repeat, else 1)"}
    )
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
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    for step in range(int(round(args.seconds * fps))):
        if step % args.action_repeat == 0:  # a new decision; held in between, as in training
            action = teacher.deterministic_action(obs)
        obs, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        frames.append(env.render())
        if terminated or truncated:
            break
    env.close()
    return frames, total


def main(argv: list[str] | None = None) -> dict:
    args = cli.parse_args(Args, __doc__, argv)
    if not args.teacher and not args.path:
        raise SystemExit("give at least one --teacher NAME or --path FILE")
    if args.action_repeat == 0:
        args.action_repeat = mompo_teachers.action_repeat(args.teacher[0]) if args.teacher else 1
    mompo_envs.check_action_repeat(args.action_repeat, "--action-repeat")
    policies = [mompo_teachers.load(t) for t in args.teacher] + [Teacher.load(p) for p in args.path]
    names = list(args.teacher) + [Path(p).stem for p in args.path]
    name = args.name or "+".join(names)
    env_id = args.env or f"mompo/{args.teacher[0] if args.teacher else ''}-v0"
    if env_id not in gym.registry:
        raise SystemExit(f"unknown env {env_id!r}; pass --env, one of {sorted(mompo_envs.ENV_IDS)}")
    import imageio.v2 as imageio

    clips, totals = zip(*(render(policy, env_id, args) for policy in policies), strict=True)
    length = max(len(c) for c in clips)  # a clip that ended early (termination) holds its last frame
    frames = [np.concatenate([c[min(i, len(c) - 1)] for c in clips], axis=1) for i in range(length)]
    args.out.mkdir(parents=True, exist_ok=True)
    fps = gym.make(env_id).metadata["render_fps"]
    video = args.out / f"{name}.mp4"
    imageio.mimwrite(video, frames, fps=fps, macro_block_size=8)
    picks = np.linspace(0, len(frames) - 1, args.frames).round().astype(int)
    strip = args.out / f"{name}.png"
    imageio.imwrite(strip, np.concatenate([frames[i] for i in picks], axis=0 if len(clips) > 1 else 1))
    result = {"env": env_id, "video": str(video), "strip": str(strip), "steps": length - 1,
              "return": {n: round(t, 1) for n, t in zip(names, totals, strict=True)}}  # fmt: skip
    if len(names) == 1:
        result["return"] = round(totals[0], 1)
    print(result)
    return result


if __name__ == "__main__":
    main()
