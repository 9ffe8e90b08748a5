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

import gymnasium as gym
import numpy as np
import torch as th

import mompo_envs  # noqa: F401
from mompo_sb3 import MOMPO, cli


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


def checkpoints(run: Path) -> list[tuple[int, Path]]:
    if run.suffix == ".zip":
        return [(0, run)]
    found = []
    for path in (run / "checkpoints").glob("*_steps.zip"):
        match = re.search(r"_(\d+)_steps\.zip$", path.name)
        if match:
            found.append((int(match.group(1)), path))
    if not found:
        raise SystemExit(f"no checkpoints (*_<steps>_steps.zip) under {run / 'checkpoints'}")
    return sorted(found)


def diagnose(model: MOMPO, env_id: str, env_kwargs: dict, episodes: int, seed: int) -> dict[str, float]:
    env = gym.make(env_id, **env_kwargs)
    returns, visited = [], []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + 10_000 + episode)
        done, total = False, 0.0
        while not done:
            visited.append(obs)
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    with th.no_grad():
        obs_tensor, _ = model.policy.obs_to_tensor(np.stack(visited))
        mean, stddev = model.policy.distribution(obs_tensor)
    per_dim = (mean.abs() > 1.0).float().mean(dim=0)
    return {
        "return_mean": float(np.mean(returns)),
        "saturated": float(per_dim.mean()),
        "dims_saturated_90pct": int((per_dim >= 0.9).sum()),
        "stddev": float(stddev.mean()),
        "mean_abs": float(mean.abs().mean()),
    }


def main(argv: list[str] | None = None) -> int:
    args = cli.parse_args(Args, __doc__, argv)
    th.set_num_threads(args.threads)
    env_kwargs = {"action_repeat": args.action_repeat} if args.action_repeat != 1 else {}
    rows = []
    for agent_steps, path in checkpoints(Path(args.run)):
        model = MOMPO.load(path, device="cpu")
        row = {"control_steps": agent_steps * args.action_repeat, "checkpoint": path.name}
        row.update(diagnose(model, args.env, env_kwargs, args.episodes, args.seed))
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
