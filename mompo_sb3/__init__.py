"""mompo_sb3: MO-MPO for Stable-Baselines3, with teacher policies as KL objectives (and SAC with the same teachers)."""

from mompo_sb3.losses import categorical_l2_project, mstep_loss, per_state_temperature, temperature_dual
from mompo_sb3.mompo import MOMPO, NonFiniteError
from mompo_sb3.objectives import ActionPenalty, Objective, RewardObjective, ValueObjective
from mompo_sb3.policies import (
    CnnMOMPOPolicy,
    CnnPolicy,
    MlpPolicy,
    MOMPOPolicy,
    MultiInputMOMPOPolicy,
    MultiInputPolicy,
)
from mompo_sb3.presets import PRESETS, Preset
from mompo_sb3.sac_teachers import SACWithTeachers
from mompo_sb3.teachers import SwitchingTeacher, Teacher, TeacherLoadError, TeacherObjective

__version__ = "0.2.0"

__all__ = [
    "MOMPO",
    "PRESETS",
    "ActionPenalty",
    "CnnMOMPOPolicy",
    "CnnPolicy",
    "MOMPOPolicy",
    "MlpPolicy",
    "MultiInputMOMPOPolicy",
    "MultiInputPolicy",
    "NonFiniteError",
    "Objective",
    "Preset",
    "RewardObjective",
    "SACWithTeachers",
    "SwitchingTeacher",
    "Teacher",
    "TeacherLoadError",
    "TeacherObjective",
    "ValueObjective",
    "categorical_l2_project",
    "mstep_loss",
    "per_state_temperature",
    "temperature_dual",
]
