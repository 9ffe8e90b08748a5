"""Objectives of MO-MPO: each gives a value Q_k(s, a_j) per state and sampled action.

- :class:`RewardObjective`: a learned distributional critic head for one reward stream
  (the task reward, or one entry of ``info["vector_reward"]``).
- :class:`ValueObjective`: computed directly from (observation, sampled actions), no critic.
  :class:`ActionPenalty` (acme's default) and the teacher objectives of
  :mod:`mompo_sb3.teachers` are value objectives. Subclass it for your own.

Every objective has a ``name`` (used in log keys) and a KL bound ``epsilon`` in
(0, log N): the "preference" for that objective in the E-step.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import torch as th


def check_epsilon(name: str, epsilon: float, n_action_samples: int, allow_negative: bool = False) -> float:
    """An E-step KL bound must lie in (0, log N) for the temperature dual to have an interior optimum."""
    try:
        value = float(epsilon)
    except (TypeError, ValueError):
        raise TypeError(f"epsilon of objective {name!r} must be a number, got {epsilon!r}") from None
    upper = math.log(n_action_samples)
    magnitude = abs(value) if allow_negative else value
    if not (0.0 < magnitude < upper):
        allowed = f"0 < |epsilon| < log(N) = {upper:.3f}" if allow_negative else f"0 < epsilon < log(N) = {upper:.3f}"
        raise ValueError(
            f"epsilon of objective {name!r} is {value!r}; allowed: {allowed} (N = {n_action_samples} action samples)"
        )
    return value


@dataclasses.dataclass
class Objective:
    """Base of all objectives: a name and a KL bound."""

    name: str
    epsilon: float

    @property
    def kl_bound(self) -> float:
        """The positive KL bound used by the E-step (``|epsilon|`` where a sign has a meaning)."""
        return self.epsilon

    learned: bool = dataclasses.field(default=False, init=False, repr=False)  # per-state, policy-chosen bound

    allows_negative_epsilon: ClassVar[bool] = False  # a signed bound (teachers: negative = move away)

    def validate(self, n_action_samples: int) -> None:
        if not self.name or not isinstance(self.name, str) or "/" in self.name:
            raise ValueError(f"objective names must be non-empty strings without '/', got {self.name!r}")
        if not self.learned:  # a learned bound is the policy's output, checked by MOMPO (policy_kwargs epsilon_max)
            self.epsilon = check_epsilon(self.name, self.epsilon, n_action_samples, self.allows_negative_epsilon)


@dataclasses.dataclass
class RewardObjective(Objective):
    """A reward stream with its own critic head. ``reward_index`` 0 is the env's scalar reward,
    i >= 1 is ``info["vector_reward"][i - 1]``."""

    reward_index: int = 0


class ValueObjective(Objective):
    """An objective computed from observations and sampled actions, without a critic.

    Subclasses implement :meth:`q_values`. Actions are in the policy's normalised units
    ([-1, 1] maps to the action space bounds). A value objective must vary with the action:
    a per-state constant gives uniform weights and has no effect.
    """

    def q_values(self, observations: th.Tensor | dict[str, th.Tensor], actions: th.Tensor) -> th.Tensor:
        """observations [B, ...] (preprocessed), actions [N, B, D] -> Q [N, B]."""
        raise NotImplementedError

    def to(self, device: th.device) -> ValueObjective:
        return self

    def describe(self) -> dict[str, Any]:
        """Plain data describing this objective, for logs and experiment records (saving does not use it:
        SB3 pickles the objectives with the model)."""
        return {"class": type(self).__name__, "name": self.name, "epsilon": self.epsilon}


@dataclasses.dataclass
class ActionPenalty(ValueObjective):
    """``Q = -||a - clip(a, -1, 1)||_2`` in normalised units: keeps the policy inside the bounds.

    acme's default for unbounded Gaussian policies (epsilon 1e-3).
    """

    name: str = "action_penalty"
    epsilon: float = 1e-3

    def q_values(self, observations, actions: th.Tensor) -> th.Tensor:
        return -th.linalg.vector_norm(actions - actions.clamp(-1.0, 1.0), dim=-1)  # [N, B]


__all__ = ["ActionPenalty", "Objective", "RewardObjective", "ValueObjective", "check_epsilon"]
