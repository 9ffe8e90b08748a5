"""The floor under an update's time on this CPU: its matrix-product work against the CPU's own matmul rate.

Counts the floating-point operations of the matrix products (``torch.utils.flop_counter``: 2 x M x N x K
per product, forward and backward) of one real update (``MOMPO.train`` or SB3's ``SAC.train``, eager:
the count is the same compiled), then measures in the same process how fast this CPU multiplies fp32
matrices at the given threads: a large product (the best case) and the update's own largest shapes
(batch 256 against widths 256-512). ``floor`` is the update's count divided by the better of the two
rates: the time no implementation of the same products in fp32 beats here; ``measured`` the update's
time as ``update_speed.py`` takes it (compiled, its allocator, median of rounds), and ``share`` the
floor's part of it (the rest: the products' shortfall from the best rate, the other operations and the
interpreter). Humanoid dimensions (obs 67, act 21), batch 256, the variants of ``update_speed.py``.

    python benchmarks/investigations/update_flops.py --threads 2
    python benchmarks/investigations/update_flops.py --variants small-budget-sac small-budget-sac-simba-joint --target-ms 12

A diagnostic for the issue's 12 ms target, not itself a target. SAC is SB3's, with SB3's networks.
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3 import SAC
from torch.utils.flop_counter import FlopCounterMode

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import update_speed  # noqa: E402  (its env and buffer filling)
from update_phases import VARIANTS  # noqa: E402  (the preset variants, as update_phases.py builds them)

from mompo_sb3 import MOMPO, cli  # noqa: E402
from mompo_sb3.runtime import tune_allocator  # noqa: E402


@dataclasses.dataclass
class Args:
    threads: int = 2
    variants: list[str] = dataclasses.field(
        default_factory=lambda: ["small-budget-sac", "small-budget-sac-simba-joint", "small-budget-simba-one-critic"],
        metadata={"help": f"MOMPO variants, of {sorted(VARIANTS)}"},
    )
    rounds: int = 5
    updates: int = dataclasses.field(default=20, metadata={"help": "updates per timing round"})
    target_ms: float = 12.0


def matmul_flops(fn: Callable[[], object]) -> int:
    """Floating-point operations of the matrix products ``fn()`` runs (forward and any backward inside it)."""
    counter = FlopCounterMode(display=False)
    with counter:
        fn()
    return int(counter.get_total_flops())


def matmul_rate(m: int, k: int, n: int, seconds: float = 0.5) -> float:
    """Best measured fp32 FLOP/s of ``[m, k] @ [k, n]`` products (``addmm``, as a Linear layer runs them)."""
    a, b, bias = th.randn(m, k), th.randn(k, n), th.randn(n)
    out = th.empty(m, n)
    for _ in range(3):
        th.addmm(bias, a, b, out=out)
    best, deadline = 0.0, time.perf_counter() + seconds
    while time.perf_counter() < deadline:
        repeats = 10
        start = time.perf_counter()
        for _ in range(repeats):
            th.addmm(bias, a, b, out=out)
        best = max(best, repeats * 2.0 * m * k * n / (time.perf_counter() - start))
    return best


def update_rate() -> float:
    """The mean rate of the update's own product shapes (batch 256, and 512 for the bootstrap's 2 samples), forward
    shapes and the backward's transposed ones alike, weighted by their work."""
    shapes = [(256, 256, 512), (256, 512, 256), (512, 256, 512), (512, 512, 256), (256, 256, 256), (256, 88, 256),
              (512, 256, 256), (256, 512, 512)]  # fmt: skip
    work = [2.0 * m * k * n for m, k, n in shapes]
    seconds = sum(w / matmul_rate(*shape, seconds=0.25) for w, shape in zip(work, shapes, strict=True))
    return sum(work) / seconds


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    unknown = set(args.variants) - set(VARIANTS)
    if unknown:
        raise SystemExit(f"unknown variants {sorted(unknown)}; choose from {sorted(VARIANTS)}")
    th.set_num_threads(args.threads)
    tune_allocator()
    rng = np.random.default_rng(0)
    env = update_speed.ShapeEnv()
    common = dict(buffer_size=20_000, n_steps=1, seed=0)

    def build(name: str | None, eager: bool):
        if name is None:
            model = SAC("MlpPolicy", env, batch_size=256, buffer_size=20_000, seed=0,
                        policy_kwargs=dict(net_arch=dict(pi=[256, 256], qf=[256, 256])))  # fmt: skip
        else:
            overrides = {**common, **VARIANTS[name], **({"compile": "none"} if eager else {})}
            overrides["policy_kwargs"] = {"v_min": 0.0, "v_max": 200.0, **overrides.get("policy_kwargs", {})}
            model = MOMPO.preset("small-budget", "MlpPolicy", env, **overrides)
        update_speed.fill(model, 5000, rng)
        return model

    names: list[str | None] = [None, *args.variants]
    flops = {}
    for name in names:
        model = build(name, eager=True)
        update_speed.time_updates(model, 2)
        flops[name] = matmul_flops(lambda model=model: model.train(gradient_steps=1, batch_size=model.batch_size))
    timed = {name: build(name, eager=False) for name in names}
    for model in timed.values():
        update_speed.time_updates(model, 5)  # warm-up (and compilation)
    times: dict[str | None, list[float]] = {name: [] for name in names}
    for _ in range(args.rounds):
        for name, model in timed.items():
            times[name].append(update_speed.time_updates(model, args.updates))
    large, shaped = matmul_rate(2048, 2048, 2048, seconds=1.0), update_rate()
    print(
        f"threads={args.threads} CPU {th.backends.cpu.get_cpu_capability()}; fp32 matmul rate: {large / 1e9:.1f} GFLOP/s "
        f"(2048^3), {shaped / 1e9:.1f} GFLOP/s (the update's shapes); {args.rounds} rounds x {args.updates} updates"
    )
    print(f"{'update':<36}{'GFLOP':>7}{'floor ms':>10}{'measured ms':>13}{'share':>7}  target")
    for name in names:
        floor = 1000 * flops[name] / max(large, shaped)
        ms = 1000 * statistics.median(times[name])
        verdict = f"floor {'<=' if floor <= args.target_ms else '>'} {args.target_ms:g} ms"
        label = "SAC (SB3, 256x256)" if name is None else f"MOMPO {name}"
        print(f"{label:<36}{flops[name] / 1e9:>7.2f}{floor:>10.1f}{ms:>13.1f}{floor / ms:>7.0%}  {verdict}")


if __name__ == "__main__":
    main()
