"""The whole training loop of a preset (env steps, replay, updates) against the same preset with ``--set`` changes.

Paired in one process: rounds alternate between the preset as it is (the baseline) and the preset with the
overrides, each round a new model (same seed) on ``mompo/humanoid-stand-v0`` (the preset's env options, action
repeat 2 for the small-budget family) trained ``--warmup`` agent steps untimed (``learning_starts`` and the
compilation), then ``--steps`` agent steps timed. Prints seconds per 1000 agent steps of each round and the median
of the paired ratios, so that a slower machine or a busy moment moves both sides alike. Written to price
``reward_scale="auto"`` (humanoid run 64's option), whose per-update cost the update benchmark does not time: the
buffer read every ``REWARD_SCALE_PERIOD`` updates and the rescaling of the critics' heads.

    python benchmarks/investigations/preset_loop.py --preset small-budget-simba-narrow-e2 --set 'reward_scale="auto"'
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from pathlib import Path

import torch as th

import mompo_envs  # noqa: F401  (registers the ids)
from mompo_sb3 import MOMPO, cli
from mompo_teachers.train import parse_overrides

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from training_loop import Timer  # noqa: E402  (the wall clock from the end of the warm-up: benchmarks/training_loop.py)


def seconds_per_1000(preset: str, overrides: dict, warmup: int, steps: int, seed: int) -> float:
    """Seconds per 1000 agent steps of ``model.learn`` after ``warmup`` agent steps."""
    model = MOMPO.preset(preset, "MlpPolicy", "mompo/humanoid-stand-v0", seed=seed, **overrides)  # its env options
    env = model.get_env()
    if warmup <= model.learning_starts:
        env.close()  # type: ignore[union-attr]
        raise ValueError(f"--warmup {warmup} must exceed the preset's learning_starts ({model.learning_starts})")
    timer = Timer(warmup)
    model.learn(warmup + steps, callback=timer)
    elapsed = time.perf_counter() - timer.start  # type: ignore[operator]
    env.close()  # type: ignore[union-attr]
    return 1000.0 * elapsed / (model.num_timesteps - timer.start_steps)


@dataclasses.dataclass
class Args:
    preset: str = "small-budget-simba-narrow-e2"
    set: list[str] = dataclasses.field(
        default_factory=lambda: ['reward_scale="auto"'],
        metadata={"help": "KEY=VALUE (JSON) MOMPO keywords of the variant, as mompo_teachers.train's --set"},
    )
    rounds: int = dataclasses.field(default=2, metadata={"help": "baseline/variant pairs"})
    warmup: int = dataclasses.field(default=6000, metadata={"help": "untimed agent steps (learning_starts, compile)"})
    steps: int = dataclasses.field(default=4000, metadata={"help": "timed agent steps per round"})
    threads: int = 2
    seed: int = 0


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    th.set_num_threads(args.threads)
    overrides = parse_overrides(args.set)
    print(f"preset {args.preset}, variant --set {' '.join(args.set)}; threads={args.threads}, {args.rounds} rounds "
          f"of {args.steps} agent steps after {args.warmup}; s per 1000 agent steps", flush=True)  # fmt: skip
    ratios = []
    for round_ in range(args.rounds):
        base = seconds_per_1000(args.preset, {}, args.warmup, args.steps, args.seed)
        variant = seconds_per_1000(args.preset, overrides, args.warmup, args.steps, args.seed)
        ratios.append(variant / base)
        print(f"round {round_}: preset {base:.2f} s, variant {variant:.2f} s, ratio {ratios[-1]:.3f}", flush=True)
    print(f"variant / preset: {statistics.median(ratios):.3f}x (median of {len(ratios)} paired ratios, "
          f"[{min(ratios):.3f}, {max(ratios):.3f}])")  # fmt: skip


if __name__ == "__main__":
    main()
