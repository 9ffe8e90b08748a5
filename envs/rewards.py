"""Scalar reward factors, bit-compatible with ``dm_control.utils.rewards.tolerance``.

dm_control's ``tolerance`` works on numpy arrays and costs several microseconds per call;
the task suite evaluates a handful of scalar factors every step, so these are written on
Python floats with :mod:`math`. They reproduce dm_control's arithmetic operation for
operation (same scale constants, same order), so results agree to the last bit or so.
"""

from __future__ import annotations

import math

import numpy as np

# value_at_margin -> scale, exactly as dm_control's ``_sigmoids`` computes it.
_GAUSSIAN_SCALE_0_1 = math.sqrt(-2.0 * math.log(0.1))


def check_margin(name: str, value: float) -> float:
    """Validate a reward margin: a finite float >= 0 (0 turns the factor into an indicator)."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number >= 0, got {value!r}") from None
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0 (0 makes it an indicator), got {value!r}")
    return value


def gaussian_lower_bound(x: float, lower: float, margin: float) -> float:
    """tolerance(x, bounds=(lower, inf), margin, sigmoid='gaussian', value_at_margin=0.1)."""
    if x >= lower:
        return 1.0
    if margin == 0.0:
        return 0.0
    scaled = ((lower - x) / margin) * _GAUSSIAN_SCALE_0_1
    return math.exp(-0.5 * scaled**2)


def gaussian_interval(x: float, lower: float, upper: float, margin: float) -> float:
    """tolerance(x, bounds=(lower, upper), margin, sigmoid='gaussian', value_at_margin=0.1)."""
    if lower <= x <= upper:
        return 1.0
    if margin == 0.0:
        return 0.0
    d = (lower - x) if x < lower else (x - upper)
    scaled = (d / margin) * _GAUSSIAN_SCALE_0_1
    return math.exp(-0.5 * scaled**2)


def linear_lower_bound(x: float, lower: float, margin: float) -> float:
    """tolerance(x, bounds=(lower, inf), margin, sigmoid='linear', value_at_margin=0)."""
    if x >= lower:
        return 1.0
    if margin == 0.0:
        return 0.0
    scaled = (lower - x) / margin  # scale = 1 - value_at_margin = 1
    return 1.0 - scaled if abs(scaled) < 1.0 else 0.0


def small_control(control: np.ndarray) -> float:
    """dm_control's control cost factor: (4 + mean_i tolerance(u_i, margin=1, quadratic)) / 5.

    With margin 1 and value_at_margin 0 the per-actuator factor is 1 - u^2 inside (-1, 1)
    and 0 outside.
    """
    magnitude = np.abs(control)
    per_actuator = np.where(magnitude < 1.0, 1.0 - magnitude**2, 0.0)
    return (4.0 + float(per_actuator.mean())) / 5.0
