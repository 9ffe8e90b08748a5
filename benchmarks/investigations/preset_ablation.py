"""Each lever of the small-budget preset on and off, on a short budget (default Pendulum-v1, 6k steps).

Starts from a configuration known to learn Pendulum in 6k steps (tests/test_mompo.py) and adds
one lever at a time, then all of them; prints and writes (CSV) the deterministic evaluation
return of each variant and seed.

    python benchmarks/investigations/preset_ablation.py --seeds 0 1 --steps 6000 --out outputs/ablation_pendulum.csv
"""

from __future__ import annotations

import csv
import dataclasses
import statistics
import time
from pathlib import Path

import gymnasium as gym
import torch as th
from stable_baselines3.common.evaluation import evaluate_policy

from mompo_sb3 import MOMPO, cli

BASE = dict(learning_starts=1000, train_freq=1, gradient_steps=1, n_steps=1, learning_rate=3e-4)
ARCH = dict(net_arch=dict(pi=[64, 64], qf=[128, 128]), v_min=-1500.0, v_max=0.0)
ENCODER = dict(critic_encoder={"width": 128, "blocks": 1, "expansion": 2}, net_arch=dict(pi=[64, 64], qf=[128]))
VARIANTS = {
    "base": ({}, {}),
    "+obs-norm": ({}, {"normalize_observations": True}),
    "+encoded-critic": ({}, ENCODER),
    "+101-atoms": ({}, {"n_atoms": 101}),
    "+n-step-5": ({"n_steps": 5}, {}),
    "+bf16": ({"bf16": True}, {}),
    "all": ({"bf16": True}, {"n_atoms": 101, "normalize_observations": True, **ENCODER}),
}


@dataclasses.dataclass
class Args:
    env: str = "Pendulum-v1"
    steps: int = 6000
    seeds: list[int] = dataclasses.field(default_factory=lambda: [0])
    variants: list[str] = dataclasses.field(default_factory=lambda: list(VARIANTS), metadata={"choices": list(VARIANTS)})
    threads: int = 1
    out: Path = Path("outputs/preset_ablation.csv")


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    th.set_num_threads(args.threads)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in args.variants:
        kwargs, policy_kwargs = VARIANTS[name]
        for seed in args.seeds:
            start = time.time()
            model = MOMPO("MlpPolicy", args.env, seed=seed, **{**BASE, **kwargs},
                          policy_kwargs={**ARCH, **policy_kwargs})  # fmt: skip
            model.learn(args.steps)
            mean, std = evaluate_policy(model, gym.make(args.env), n_eval_episodes=10, deterministic=True)
            rows.append({"variant": name, "seed": seed, "steps": args.steps, "return_mean": round(mean, 1),
                         "return_std": round(std, 1), "wall_s": round(time.time() - start, 1)})  # fmt: skip
            print(rows[-1], flush=True)
            with open(args.out, "w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=list(rows[0]))
                writer.writeheader()
                writer.writerows(rows)
    print(f"\n{'variant':<18}{'mean over seeds':>16}")
    for name in args.variants:
        values = [r["return_mean"] for r in rows if r["variant"] == name]
        print(f"{name:<18}{statistics.mean(values):>16.1f}")


if __name__ == "__main__":
    main()
