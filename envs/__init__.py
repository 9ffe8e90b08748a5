"""mompo_envs: dm_control humanoid and point_mass tasks as Gymnasium environments.

Importing this package registers the ids below with Gymnasium (string entry points,
``max_episode_steps=1000``); ``gymnasium.make("mompo_envs:" + id)`` imports it for you.

| id | class |
|---|---|
| ``mompo/humanoid-stand-v0`` | :class:`HumanoidStandEnv` |
| ``mompo/humanoid-walk-v0`` | :class:`HumanoidWalkEnv` |
| ``mompo/humanoid-walk-upright-terminating-v0`` | :class:`HumanoidWalkUprightTerminatingEnv` |
| ``mompo/point_mass-line-x-v0`` | :class:`PointMassLineXEnv` |
| ``mompo/point_mass-line-y-v0`` | :class:`PointMassLineYEnv` |
| ``mompo/point_mass-origin-v0`` | :class:`PointMassOriginEnv` |
"""

from __future__ import annotations

import os as _os

# Choose a headless OpenGL backend before dm_control is imported: with MUJOCO_GL unset and
# no display, dm_control would try GLFW and fail to render.
if "MUJOCO_GL" not in _os.environ and not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
    _os.environ["MUJOCO_GL"] = "egl"

from gymnasium.envs.registration import register, registry  # noqa: E402

from mompo_envs.base import DmControlEnv, check_action_repeat  # noqa: E402
from mompo_envs.humanoid import HumanoidStandEnv, HumanoidWalkEnv, HumanoidWalkUprightTerminatingEnv  # noqa: E402
from mompo_envs.point_mass import PointMassLineXEnv, PointMassLineYEnv, PointMassOriginEnv  # noqa: E402

ENV_IDS = {
    "mompo/humanoid-stand-v0": "mompo_envs.humanoid:HumanoidStandEnv",
    "mompo/humanoid-walk-v0": "mompo_envs.humanoid:HumanoidWalkEnv",
    "mompo/humanoid-walk-upright-terminating-v0": "mompo_envs.humanoid:HumanoidWalkUprightTerminatingEnv",
    "mompo/point_mass-line-x-v0": "mompo_envs.point_mass:PointMassLineXEnv",
    "mompo/point_mass-line-y-v0": "mompo_envs.point_mass:PointMassLineYEnv",
    "mompo/point_mass-origin-v0": "mompo_envs.point_mass:PointMassOriginEnv",
}

#: dm_control (domain, task) each id reproduces at default settings (None: no dm_control twin).
DM_CONTROL_TWIN = {
    "mompo/humanoid-stand-v0": ("humanoid", "stand"),
    "mompo/humanoid-walk-v0": ("humanoid", "walk"),
    "mompo/humanoid-walk-upright-terminating-v0": None,
    "mompo/point_mass-line-x-v0": None,
    "mompo/point_mass-line-y-v0": None,
    "mompo/point_mass-origin-v0": ("point_mass", "easy"),
}

for _env_id, _entry_point in ENV_IDS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, max_episode_steps=1000)

__all__ = [
    "DM_CONTROL_TWIN",
    "ENV_IDS",
    "DmControlEnv",
    "check_action_repeat",
    "HumanoidStandEnv",
    "HumanoidWalkEnv",
    "HumanoidWalkUprightTerminatingEnv",
    "PointMassLineXEnv",
    "PointMassLineYEnv",
    "PointMassOriginEnv",
]
