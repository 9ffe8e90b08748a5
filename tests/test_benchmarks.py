"""The benchmark scripts' own machinery (not their timings)."""

from __future__ import annotations

import sys
from pathlib import Path

import torch as th
from helpers import small_model

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import update_phases  # noqa: E402


def test_update_phases_times_every_part_of_the_real_update():
    """Each phase's timer is reached by MOMPO's own update (a renamed or bypassed part would read 0), and the
    process-wide wrappers come off again."""
    model = small_model(seed=0, target_update_period=1)  # a target update in every update
    model.learn(120)
    backward, clip = th.Tensor.backward, th.nn.utils.clip_grad_norm_
    timers = update_phases.Timers()
    restore = update_phases.instrument(model, timers)
    try:
        timers.on = True
        model.train(gradient_steps=1, batch_size=model.batch_size)
    finally:
        timers.on = False
        restore()
    assert set(timers.current) == set(update_phases.PHASES)
    assert all(value > 0 for value in timers.current.values()), dict(timers.current)
    assert th.Tensor.backward is backward and th.nn.utils.clip_grad_norm_ is clip
