"""Soak test: a long MOMPO run with two teacher objectives, watching every logged quantity.

    python benchmarks/soak.py --updates 100000            # ~10 minutes on 2 cores
    python benchmarks/soak.py --updates 2000 --threads 1  # a quick look

point_mass origin, the two shipped line teachers (bound 0.1 each), task bound 0.01, small
networks, one update per env step. Every update's statistics are recorded (not only the
logger's averages). Reports updates per second, the range of every temperature and alpha,
the fraction of updates whose ``kl_q_rel`` lies in [0.5, 2] per objective, and whether every
logged quantity stayed finite; writes the per-update statistics to ``--out`` (CSV, every
``--csv-every`` updates) and a JSON summary beside it.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
import torch as th

import mompo_envs  # noqa: F401
import mompo_teachers
from mompo_sb3 import MOMPO, cli, update


@dataclasses.dataclass
class Args:
    updates: int = 100_000
    threads: int = 2
    seed: int = 0
    csv_every: int = 100
    out: Path = Path("outputs/soak/soak.csv")


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    th.set_num_threads(args.threads)
    learning_starts = 1000
    model = MOMPO(
        "MlpPolicy",
        "mompo/point_mass-origin-v0",
        epsilon=0.01,
        teachers={"x": mompo_teachers.path("point_mass-line-x"), "y": mompo_teachers.path("point_mass-line-y")},
        teacher_epsilon=0.1,
        policy_kwargs=dict(net_arch=dict(pi=[64, 64], qf=[128, 128]), v_min=0.0, v_max=100.0),
        learning_starts=learning_starts,
        train_freq=1,
        gradient_steps=1,
        batch_size=256,
        buffer_size=200_000,
        seed=args.seed,
    )
    names = [o.name for o in model.objectives]
    records: list[dict[str, float]] = []
    original_record = model._record

    def record(stats: dict[str, th.Tensor]) -> None:
        records.append(dict(update.stat_names(stats, names, [])))
        original_record(stats)

    model._record = record  # type: ignore[method-assign]
    start = time.perf_counter()
    model.learn(learning_starts + args.updates)
    elapsed = time.perf_counter() - start
    keys = list(records[0])
    values = {k: np.array([r[k] for r in records]) for k in keys}
    finite = {k: bool(np.isfinite(v).all()) for k, v in values.items()}
    summary = {
        "updates": len(records),
        "updates_per_s": round(len(records) / elapsed, 1),
        "wall_s": round(elapsed, 1),
        "all_finite": all(finite.values()),
        "non_finite": [k for k, ok in finite.items() if not ok],
        "temperature_range": {
            n: [float(values[f"{n}/temperature"].min()), float(values[f"{n}/temperature"].max())] for n in names
        },
        "alpha_mean_range": [float(values["alpha_mean"].min()), float(values["alpha_mean"].max())],
        "alpha_stddev_range": [float(values["alpha_stddev"].min()), float(values["alpha_stddev"].max())],
        "kl_q_rel_in_0.5_2": {
            n: round(float(np.mean((values[f"{n}/kl_q_rel"] >= 0.5) & (values[f"{n}/kl_q_rel"] <= 2.0))), 4) for n in names
        },
        "kl_q_rel_in_0.5_2_after_first_10pct": {
            n: round(float(np.mean(((v := values[f"{n}/kl_q_rel"][len(records) // 10 :]) >= 0.5) & (v <= 2.0))), 4)
            for n in names
        },
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["update", *keys])
        for i in range(0, len(records), args.csv_every):
            writer.writerow([i + 1, *(f"{values[k][i]:.6g}" for k in keys)])
    args.out.with_suffix(".json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    if not summary["all_finite"] or any(not math.isfinite(x) for r in summary["temperature_range"].values() for x in r):
        raise SystemExit("non-finite statistics: see the CSV")


if __name__ == "__main__":
    main()
