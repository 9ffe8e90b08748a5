"""The paper's experiments as declarative sweeps, run on Ray Tune (or serially), with statistics.

    python -m mompo_sb3.experiments list
    python -m mompo_sb3.experiments run point_mass-teachers-speedup [--seeds N] [--address ray://...]
    python -m mompo_sb3.experiments plot point_mass-teachers-speedup

See ``docs/experiments.md``.
"""

from mompo_sb3.experiments.analysis import analyse, iqm, mean_ci
from mompo_sb3.experiments.config import (
    Budget,
    ConfigError,
    Figure,
    Setting,
    Switch,
    TeacherSpec,
    Trial,
    expand,
    validate,
)
from mompo_sb3.experiments.figures import FIGURES, get_figure
from mompo_sb3.experiments.sweep import prepare, run_ray, run_serial, sweep_dir
from mompo_sb3.experiments.teachers import TEACHER_FACTORIES
from mompo_sb3.experiments.trial import MEASURES, run_trial

__all__ = [
    "FIGURES",
    "MEASURES",
    "TEACHER_FACTORIES",
    "Budget",
    "ConfigError",
    "Figure",
    "Setting",
    "Switch",
    "TeacherSpec",
    "Trial",
    "analyse",
    "expand",
    "get_figure",
    "iqm",
    "mean_ci",
    "prepare",
    "run_ray",
    "run_serial",
    "run_trial",
    "sweep_dir",
    "validate",
]
