#!/usr/bin/env python
"""The shipped stand teacher's own return on humanoid-stand, dense and sparse (stand_margin = upright_margin = 0).

10 deterministic episodes (the teacher's mean action, clipped to the bounds), seeds 10000+ (the experiments'
evaluation seeds), at the teacher's action repeat, 1 torch thread. Run: ``MUJOCO_GL=egl python THIS_FILE``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th

import mompo_envs  # noqa: F401  (registers the ids)
import mompo_teachers


def main() -> None:
    th.set_num_threads(1)
    teacher = mompo_teachers.load("humanoid-stand")
    repeat = mompo_teachers.action_repeat("humanoid-stand")
    for name, knobs in [("dense", {}), ("sparse", {"stand_margin": 0.0, "upright_margin": 0.0})]:
        env = gym.make("mompo/humanoid-stand-v0", action_repeat=repeat, **knobs)
        returns = []
        for episode in range(10):
            obs, _ = env.reset(seed=10_000 + episode)
            done, total = False, 0.0
            while not done:
                with th.no_grad():
                    mean, _ = teacher.distribution(th.as_tensor(obs, dtype=th.float32)[None])
                obs, reward, terminated, truncated, _ = env.step(np.clip(mean[0].numpy(), -1.0, 1.0))
                total += float(reward)
                done = terminated or truncated
            returns.append(total)
        print(f"{name}: {np.mean(returns):.1f} ± {np.std(returns):.1f}  {np.round(returns, 1).tolist()}")


if __name__ == "__main__":
    main()
