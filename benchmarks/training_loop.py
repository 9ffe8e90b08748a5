"""Full training-loop speed of MOMPO on mompo/humanoid-stand-v0 at the paper's settings.

Paper settings: batch 256, N = 20, policy (256, 256, 256), critic (512, 512, 256), 51 atoms,
n-step 5, one gradient step per 8 environment transitions (samples per insert 32). Reports
env steps/s of ``model.learn`` after the warm-up (``learning_starts`` and compilation), with
``--n-envs`` environments in a DummyVecEnv (``train_freq`` = 8 / n_envs vector steps, so
still 8 transitions per update). Variants: ``fp32`` (the defaults), ``bf16-target``
(``bf16="target"``), ``bf16-all`` (``bf16=True``), ``bf16-all-compiled``
(+ ``compile="update"``).

    python benchmarks/training_loop.py --steps 8000 --n-envs 1 4
"""

from __future__ import annotations

import dataclasses
import time

import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import mompo_envs  # noqa: F401
from mompo_sb3 import MOMPO, cli
from mompo_sb3.runtime import SPEED_VARIANTS


class Timer(BaseCallback):
    """Wall-clock time between the end of the warm-up and the end of training."""

    def __init__(self, warmup: int) -> None:
        super().__init__()
        self.warmup, self.start, self.start_steps = warmup, None, 0

    def _on_step(self) -> bool:
        if self.start is None and self.num_timesteps >= self.warmup:
            self.start, self.start_steps = time.perf_counter(), self.num_timesteps
        return True


def measure(n_envs: int, steps: int, variant: str, warmup: int) -> float:
    env = make_vec_env("mompo/humanoid-stand-v0", n_envs=n_envs, seed=0)
    model = MOMPO("MlpPolicy", env, seed=0, learning_starts=1000, train_freq=max(8 // n_envs, 1), n_steps=5,
                  policy_kwargs=dict(v_min=0.0, v_max=100.0), **SPEED_VARIANTS[variant])  # fmt: skip
    timer = Timer(warmup)
    model.learn(warmup + steps, callback=timer)
    return (model.num_timesteps - timer.start_steps) / (time.perf_counter() - timer.start)


@dataclasses.dataclass
class Args:
    steps: int = dataclasses.field(default=6000, metadata={"help": "timed env steps after the warm-up"})
    warmup: int = dataclasses.field(default=2000, metadata={"help": "untimed steps (replay warm-up, compilation)"})
    n_envs: list[int] = dataclasses.field(default_factory=lambda: [1, 4])
    threads: int = 2
    variants: list[str] = dataclasses.field(default_factory=lambda: ["fp32", "bf16-target", "bf16-all-compiled"],
                                            metadata={"choices": list(SPEED_VARIANTS)})  # fmt: skip
    target: float = dataclasses.field(default=400.0, metadata={"help": "target env steps/s"})


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    th.set_num_threads(args.threads)
    print(f"{'n_envs':>6} {'variant':>12} {'env steps/s':>12}")
    for n_envs in args.n_envs:
        for variant in args.variants:
            rate = measure(n_envs, args.steps, variant, args.warmup)
            mark = "ok" if rate >= args.target else f"below target {args.target:.0f}"
            print(f"{n_envs:>6} {variant:>12} {rate:>12.0f}  {mark}", flush=True)


if __name__ == "__main__":
    main()
