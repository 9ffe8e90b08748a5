"""The teachers of an experiment's settings: shipped names or files (:func:`mompo_sb3.teachers.resolve_teacher`),
switching pairs, stddev-scaled copies, and teachers built for one experiment (``"factory:NAME"``)."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from mompo_sb3.experiments.errors import ConfigError
from mompo_sb3.teachers import resolve_teacher

if TYPE_CHECKING:
    from mompo_sb3.experiments.config import TeacherSpec


def make_push_right_teacher(path: Path) -> Path:
    """A misleading point_mass teacher: mean action (+0.8, 0) everywhere, stddev ~0.31 (it drives into the wall x = +0.3)."""
    import torch as th

    from mompo_sb3.mompo import MOMPO

    model = MOMPO(
        "MlpPolicy", "mompo/point_mass-line-x-v0", seed=123, policy_kwargs={"net_arch": {"pi": [64, 64], "qf": [64]}}
    )
    with th.no_grad():
        model.policy.actor.mean_head.weight.zero_()
        model.policy.actor.mean_head.bias.copy_(th.tensor([0.8, 0.0]))
        model.policy.actor.stddev_head.weight.zero_()
        model.policy.actor.stddev_head.bias.fill_(-1.0)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.zip")
    model.save(tmp)
    os.replace(tmp, path)  # atomic: trials building it at once never read a half-written file
    return path


#: Teachers built for an experiment (``TeacherSpec(source="factory:NAME")``), written once per sweep.
TEACHER_FACTORIES: dict[str, Callable[[Path], Path]] = {"point_mass-push-right": make_push_right_teacher}


def teacher_path(source: str, cache_dir: Path | None) -> Path:
    if source.startswith("factory:"):
        name = source[len("factory:") :]
        if name not in TEACHER_FACTORIES:
            raise ConfigError(f"unknown teacher factory {name!r}; known: {sorted(TEACHER_FACTORIES)}")
        if cache_dir is None:
            import tempfile

            cache_dir = Path(tempfile.mkdtemp(prefix="mompo_teachers_"))
        cache_dir.mkdir(parents=True, exist_ok=True)
        path = cache_dir / f"{name}.zip"
        return path if path.is_file() else TEACHER_FACTORIES[name](path)
    return resolve_teacher(source)


def build_teacher(spec: TeacherSpec, cache_dir: Path | None):
    """The :class:`~mompo_sb3.Teacher` (or :class:`~mompo_sb3.SwitchingTeacher`) of a spec."""
    from mompo_sb3.teachers import SwitchingTeacher, Teacher

    if spec.switch is not None:
        sw = spec.switch
        below = Teacher.load(teacher_path(sw.below, cache_dir))
        above = Teacher.load(teacher_path(sw.above, cache_dir))
        return SwitchingTeacher(sw.feature_index, sw.threshold, below, above)
    assert spec.source is not None
    teacher = Teacher.load(teacher_path(spec.source, cache_dir))
    return teacher if spec.stddev_scale is None else teacher.with_stddev_scale(spec.stddev_scale)


__all__ = ["TEACHER_FACTORIES", "build_teacher", "make_push_right_teacher", "teacher_path"]
