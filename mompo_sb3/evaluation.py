"""Deterministic evaluation episodes: the one loop that training (``mompo_teachers.train``), the experiments'
trials and the examples run, each adding its own measures on what it returns."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Episodes:
    """What a set of evaluation episodes gives: per episode its return, length, last observation and last
    ``info``, the summed ``info["vector_reward"]`` where the env has one, and (``record=True``) the
    observations it visited, in order (the first of each episode is its reset observation)."""

    returns: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    final_observations: list[Any] = field(default_factory=list)
    final_infos: list[dict] = field(default_factory=list)
    vector_returns: list[np.ndarray] = field(default_factory=list)
    visited: list[list[Any]] = field(default_factory=list)

    def summary(self) -> dict[str, float]:
        return {"return_mean": float(np.mean(self.returns)), "return_std": float(np.std(self.returns))}


def run_episodes(
    policy: Any,
    env: Any,
    seeds: Sequence[int],
    record: bool = False,
) -> Episodes:
    """One deterministic episode per seed (``env.reset(seed=s)``). ``policy`` is an SB3 model (its
    ``predict(obs, deterministic=True)``) or a function ``obs -> action``."""
    act: Callable[[Any], Any] = (
        (lambda obs: policy.predict(obs, deterministic=True)[0]) if hasattr(policy, "predict") else policy
    )
    out = Episodes()
    for seed in seeds:
        obs, info = env.reset(seed=int(seed))
        states = [obs] if record else []
        total, steps, vector, done = 0.0, 0, None, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            total += float(reward)
            steps += 1
            if "vector_reward" in info:
                vector = np.array(info["vector_reward"], dtype=np.float64) + (0.0 if vector is None else vector)
            if record:
                states.append(obs)
            done = terminated or truncated
        out.returns.append(total)
        out.lengths.append(steps)
        out.final_observations.append(obs)
        out.final_infos.append(info)
        if vector is not None:
            out.vector_returns.append(vector)
        if record:
            out.visited.append(states)
    return out


__all__ = ["Episodes", "run_episodes"]
