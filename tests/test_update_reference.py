"""The update's behaviour is pinned: seeded updates reproduce recorded parameter changes and statistics.

``tests/data/update_reference.json`` was recorded on the development machine from the update
as it was before it moved into ``mompo_sb3/update.py`` (the refactored update reproduced every
parameter of these runs bit for bit there; see CHANGELOG.md). The comparison here allows for
another CPU's float rounding (rtol 1e-3 on each tensor's change), which is far below what any
change of the update's formulas does to 40 updates. Regenerate deliberately, after a change of
behaviour that is meant, with ``python tests/test_update_reference.py --write``.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest
import torch as th

sys.path.insert(0, str(Path(__file__).parent))
from helpers import small_model  # noqa: E402

REFERENCE = Path(__file__).parent / "data" / "update_reference.json"


def _configs():
    import mompo_envs  # noqa: F401

    # the line teachers the reference was recorded with (shipped until 2026-12-25; slim copies, the actor alone):
    # the reference pins MOMPO's update, so its inputs must not change when the shipped teachers do
    teachers = {axis: REFERENCE.parent / f"point_mass-line-{axis}-reference.zip" for axis in ("x", "y")}
    return {
        "paper": lambda: small_model(seed=0),
        "teachers-learned": lambda: small_model(
            "mompo/point_mass-origin-v0", seed=0, teachers=teachers, teacher_epsilon="learned"
        ),  # fmt: skip
        "teachers-negative-polyak": lambda: small_model(
            "mompo/point_mass-origin-v0", seed=0, teachers=teachers, teacher_epsilon=[0.1, -0.05], tau=0.05, n_steps=3
        ),  # fmt: skip
        "encoded-normalised": lambda: small_model(
            seed=0,
            policy_kwargs=dict(
                normalize_observations=True,
                critic_encoder={"width": 32, "blocks": 1, "expansion": 2},
                net_arch=dict(pi=[32, 32], qf=[32]),
            ),
        ),  # fmt: skip
    }


def run(name: str) -> dict:
    """40 updates (90 env steps, learning from step 50) of one configuration, single-threaded."""
    threads = th.get_num_threads()
    th.set_num_threads(1)
    try:
        model = _configs()[name]()
        start = {k: v.detach().clone() for k, v in model.policy.state_dict().items()}
        model.learn(90)
    finally:
        th.set_num_threads(threads)
    end = model.policy.state_dict()
    changes = {k: float((end[k].double() - start[k].double()).norm()) for k in start if start[k].is_floating_point()}
    stats = {k: float(v) for k, v in model.logger.name_to_value.items() if k.startswith("train/")}
    return {"updates": model._n_updates, "changes": changes, "stats": stats}


@pytest.mark.parametrize("name", ["paper", "teachers-learned", "teachers-negative-polyak", "encoded-normalised"])
def test_seeded_updates_reproduce_the_recorded_ones(name):
    reference = json.loads(REFERENCE.read_text())[name]
    result = run(name)
    assert result["updates"] == reference["updates"] == 40
    assert set(result["changes"]) == set(reference["changes"])
    moved = 0
    for key, expected in reference["changes"].items():
        assert math.isclose(result["changes"][key], expected, rel_tol=1e-3, abs_tol=1e-7), (
            key,
            result["changes"][key],
            expected,
        )
        moved += expected > 0
    assert moved > len(reference["changes"]) // 2  # the comparison is about parameters that did change
    assert set(result["stats"]) == set(reference["stats"])
    for key, expected in reference["stats"].items():
        assert math.isclose(result["stats"][key], expected, rel_tol=1e-3, abs_tol=1e-5), (key, result["stats"][key], expected)


if __name__ == "__main__":
    if "--write" not in sys.argv:
        sys.exit("usage: python tests/test_update_reference.py --write   (records tests/data/update_reference.json)")
    REFERENCE.parent.mkdir(exist_ok=True)
    REFERENCE.write_text(json.dumps({name: run(name) for name in _configs()}, indent=1, sort_keys=True) + "\n")
    print(f"wrote {REFERENCE}")
