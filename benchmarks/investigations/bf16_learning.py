"""Effect of the fast options on learning: the same runs in fp32, with the bf16 target pass,
with the bf16 target pass + bf16 online critic, and with both plus the compiled update.

Pendulum-v1 (the CI learning task's settings), several seeds each, deterministic evaluation
over 10 episodes at the end. Prints a table and writes ``--out`` (CSV).

    python benchmarks/investigations/bf16_learning.py --seeds 3 --steps 6000
    python benchmarks/investigations/bf16_learning.py --variants fp32 bf16-all-compiled
"""

from __future__ import annotations

import csv
import dataclasses
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.evaluation import evaluate_policy

from mompo_sb3 import MOMPO, cli
from mompo_sb3.runtime import SPEED_VARIANTS


def run(seed: int, steps: int, variant: str) -> tuple[float, float]:
    model = MOMPO(
        "MlpPolicy", "Pendulum-v1", seed=seed, learning_starts=1000, train_freq=1, n_steps=1,
        learning_rate=3e-4, policy_kwargs=dict(net_arch=dict(pi=[64, 64], qf=[256, 256]), v_min=-1500.0, v_max=0.0),
        **SPEED_VARIANTS[variant],
    )  # fmt: skip
    start = time.time()
    model.learn(steps)
    elapsed = time.time() - start
    mean, _ = evaluate_policy(model, gym.make("Pendulum-v1"), n_eval_episodes=10)
    return float(mean), elapsed


@dataclasses.dataclass
class Args:
    seeds: int = 3
    steps: int = 6000
    threads: int = 2
    variants: list[str] = dataclasses.field(default_factory=lambda: list(SPEED_VARIANTS),
                                            metadata={"choices": list(SPEED_VARIANTS)})  # fmt: skip
    out: Path = Path("outputs/bf16_learning.csv")


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    th.set_num_threads(args.threads)
    rows = []
    for seed in range(args.seeds):
        for variant in args.variants:
            ret, elapsed = run(seed, args.steps, variant)
            rows.append({"seed": seed, "variant": variant, "return": ret, "seconds": elapsed})
            print(rows[-1], flush=True)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            with open(args.out, "w", newline="") as f:  # rewritten after every run: a checkpoint
                writer = csv.DictWriter(f, fieldnames=list(rows[0]))
                writer.writeheader()
                writer.writerows(rows)
    for variant in args.variants:
        values = np.array([r["return"] for r in rows if r["variant"] == variant])
        print(f"{variant}: return {values.mean():.1f} +- {values.std():.1f} over {len(values)} seeds ({args.steps} steps)")


if __name__ == "__main__":
    main()
