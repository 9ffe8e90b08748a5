"""mompo_teachers: teacher policies shipped with mompo-sb3, and how they were trained.

    import mompo_teachers
    mompo_teachers.available()                 # ['point_mass-line-x', 'point_mass-line-y', ...]
    teacher = mompo_teachers.load("point_mass-line-x")   # a mompo_sb3.Teacher (safe loading)
    path = mompo_teachers.path("point_mass-line-x")      # the SB3 zip, e.g. for MOMPO.load
    mompo_teachers.info("point_mass-line-x")             # command, seed, steps, evaluation

``python -m mompo_teachers.train TASK`` trains a new one (see ``teachers/README.md``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

ZOO = Path(__file__).resolve().parent / "zoo"


def available() -> list[str]:
    """Names of the shipped teachers."""
    return sorted(p.stem for p in ZOO.glob("*.zip"))


def path(name: str) -> Path:
    """The zip of a shipped teacher; a clear error lists the names that exist."""
    candidate = ZOO / f"{name}.zip"
    if not candidate.exists():
        raise KeyError(f"no shipped teacher named {name!r}; available: {available()}")
    return candidate


def action_repeat(name: str) -> int:
    """The action repeat a shipped teacher was trained (and evaluated) with (1 when its JSON names none)."""
    return int((info(name).get("env_kwargs") or {}).get("action_repeat", 1))


def info(name: str) -> dict[str, Any]:
    """How the teacher was trained and how it evaluated (the JSON written by the training script)."""
    record = ZOO / f"{name}.json"
    if not record.exists():
        path(name)  # raises with the available names
        return {}
    return json.loads(record.read_text())


def load(name: str, device: str = "cpu"):
    """The shipped teacher as a :class:`mompo_sb3.Teacher`."""
    from mompo_sb3 import Teacher

    return Teacher.load(path(name), device=device)


__all__ = ["ZOO", "action_repeat", "available", "info", "load", "path"]
