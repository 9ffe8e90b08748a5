"""Evaluate a run's checkpoints: return, policy saturation and stddev along training, one CSV row each.

    python examples/checkpoint_diagnostics.py runs/humanoid-stand-s0-run3 --env mompo/humanoid-stand-v0 \
        --action-repeat 2 --episodes 2 --out docs/results/humanoid-stand/saturation_run3.csv

``saturated``: the fraction of (state, action dimension) pairs of the deterministic episodes whose
policy mean lies outside the action bounds (normalised units): there every sampled action is
clipped to the same bound, so that joint no longer explores. ``stddev``: the policy's mean stddev
on the same states.
"""

from __future__ import annotations

import csv
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import torch as th

from mompo_sb3 import MOMPO, cli
from mompo_teachers.train import evaluate

#: the columns taken from ``mompo_teachers.train.evaluate`` (the same episodes as a training run's evaluations)
FIELDS = ("return_mean", "saturated", "dims_saturated_90pct", "stddev", "mean_abs")


@dataclass
class Args:
    run: str = field(
        metadata={"positional": True, "help": "a run folder with checkpoints/ (*_<agent steps>_steps.zip), or one zip"}
    )
    env: str = "mompo/humanoid-stand-v0"
    action_repeat: int = 2
    episodes: int = 2
    seed: int = 0
    threads: int = 1
    out: str = "outputs/checkpoint_diagnostics.csv"


def agent_steps_of(path: Path) -> int | None:
    match = re.search(r"_(\d+)_steps\.zip$", path.name)
    return int(match.group(1)) if match else None


def checkpoints(run: Path) -> list[tuple[int, Path]]:
    """(agent steps, zip) in step order; one zip given: its steps from the name (0 if it has none)."""
    if run.suffix == ".zip":
        if not run.is_file():
            raise SystemExit(f"no such checkpoint: {run}")
        return [(agent_steps_of(run) or 0, run)]
    found = [(steps, p) for p in (run / "checkpoints").glob("*_steps.zip") if (steps := agent_steps_of(p)) is not None]
    if not found:
        raise SystemExit(f"no checkpoints (*_<steps>_steps.zip) under {run / 'checkpoints'}")
    return sorted(found)


def main(argv: list[str] | None = None) -> int:
    args = cli.parse_args(Args, __doc__, argv)
    th.set_num_threads(args.threads)
    env_kwargs = {"action_repeat": args.action_repeat} if args.action_repeat != 1 else {}
    rows = []
    for agent_steps, path in checkpoints(Path(args.run)):
        model = MOMPO.load(path, device="cpu")
        row = {"control_steps": agent_steps * args.action_repeat, "checkpoint": path.name}
        result = evaluate(model, args.env, args.episodes, args.seed, env_kwargs)
        row.update({key: result[key] for key in FIELDS})
        rows.append(row)
        print(", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
