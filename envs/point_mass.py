"""dm_control's point_mass as Gymnasium environments: reach the origin, the line x = 0 or y = 0."""

from __future__ import annotations

import math
from typing import Any, ClassVar

from dm_control.suite import point_mass as dmc_point_mass

from mompo_envs.base import DmControlEnv
from mompo_envs.rewards import gaussian_interval, small_control

_TARGETS = ("origin", "line_x", "line_y")

_MANUAL = """
    ## Observation space
    ``flat_observation=True`` (default): ``Box(-inf, inf, (4,))``; ``False``: a ``Dict``.

    | indices | key | meaning |
    |---|---|---|
    | 0-1 | ``position`` | (x, y) of the mass (m), each in [-0.29, 0.29] |
    | 2-3 | ``velocity`` | (vx, vy) (m/s) |

    ## Action space
    ``Box(-1, 1, (2,))``: the force along x and along y (dm_control's ``easy`` gains).

    ## Rewards
    ``reward = near * small_control`` with ``near`` = tolerance(distance, (0, 0.015),
    margin=0.015, gaussian), ``small_control`` = (4 + mean_i (1 - u_i^2)_+) / 5, both in
    ``info`` with ``distance``. The distance depends on the target (see the class).

    ## Starting state
    Position uniform in the joint ranges (+-0.29 m), velocity 0; ``reset(seed=s)`` matches
    ``dm_control.suite.load("point_mass", "easy", task_kwargs={"random": s})``.

    ## Episode end
    Truncation at 1000 steps (20 s, ``gymnasium.make``'s TimeLimit); no termination except
    on a physics error (``info["physics_error"]``; reward 0).

    ## Arguments
    ``render_mode`` (None, ``"rgb_array"``, ``"human"``), ``width`` = 320, ``height`` = 240,
    ``camera_id`` = 0, ``flat_observation`` = True, ``obs_dtype`` = np.float32 (or np.float64),
    ``action_repeat`` = 1 (control steps per action, rewards summed; the time limit counts control steps).
    Physics step 0.02 s, one sub-step; ``render_fps`` = 50.

    ## Version History
    * v0: initial version (mompo-sb3 0.1.0). mompo-sb3 0.2.0 added the ``action_repeat``
      argument; its default (1) leaves every output unchanged.
"""


class PointMassEnv(DmControlEnv):
    """Base of the point_mass tasks; ``target`` picks the distance the reward uses."""

    control_timestep: ClassVar[float] = 0.02
    observation_fields: ClassVar[tuple[tuple[str, int], ...]] = (("position", 2), ("velocity", 2))
    target: ClassVar[str] = "origin"

    def _build(self) -> None:
        self.physics = dmc_point_mass.Physics.from_xml_string(*dmc_point_mass.get_model_and_assets())
        self._task = dmc_point_mass.PointMass(randomize_gains=False, random=0)
        model, d = self.physics.model.ptr, self.physics.data.ptr
        self._target_geom = model.geom("target").id
        self._mass_geom = model.geom("pointmass").id
        self.target_size = float(model.geom_size[self._target_geom, 0])
        self._qpos, self._qvel, self._geom_xpos = d.qpos, d.qvel, d.geom_xpos

    def _write_observation(self) -> None:
        obs = self._obs64
        obs[0:2] = self._qpos
        obs[2:4] = self._qvel

    def distance(self) -> float:
        """Distance from the mass to this task's target (m)."""
        target, mass = self._geom_xpos[self._target_geom], self._geom_xpos[self._mass_geom]
        if self.target == "line_x":
            return abs(float(target[0]) - float(mass[0]))
        if self.target == "line_y":
            return abs(float(target[1]) - float(mass[1]))
        dx, dy, dz = (float(target[i]) - float(mass[i]) for i in range(3))
        return math.sqrt(dx * dx + dy * dy + dz * dz)

    def _reward(self) -> tuple[float, dict[str, float]]:
        distance = self.distance()
        near = gaussian_interval(distance, 0.0, self.target_size, self.target_size)
        control = small_control(self._ctrl)
        return near * control, {"near": near, "small_control": control, "distance": distance}


class PointMassOriginEnv(PointMassEnv):
    __doc__ = (
        """dm_control's ``point_mass`` ``easy`` task: bring the mass to the target at (0, 0).

    ## Description
    A 0.3 kg mass slides on a plane; the distance is the Euclidean distance to the origin
    target (radius 0.015 m). This is the task the paper composes the two line teachers for.
"""
        + _MANUAL
    )
    target: ClassVar[str] = "origin"


class _PointMassLineEnv(PointMassEnv):
    """A line task: ``start_on_line`` in [0, 1] is the probability that an episode starts on the line
    (the rewarded coordinate 0, the other as drawn, at rest). The default, 0, draws dm_control's
    start states (``reset(seed=s)`` as dm_control's); with p > 0, each reset draws one more number
    from the task's RNG. A teacher trained with starts on its line learns what to do there (hold
    still: any force costs reward through ``small_control``) rather than extrapolating from the
    states it passes through on the way to it."""

    _axis: ClassVar[int] = 0

    def __init__(self, start_on_line: float = 0.0, **kwargs: Any) -> None:
        try:
            value = float(start_on_line)
        except (TypeError, ValueError):
            raise TypeError(f"start_on_line must be a probability in [0, 1], got {start_on_line!r}") from None
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"start_on_line must be a probability in [0, 1], got {start_on_line!r}")
        self.start_on_line = value
        super().__init__(**kwargs)

    @classmethod
    def allowed_kwargs(cls) -> set[str]:
        return super().allowed_kwargs() | {"start_on_line"}

    def _task_kwargs(self) -> dict[str, Any]:
        return {"start_on_line": self.start_on_line}

    def _initialize_episode(self) -> None:
        super()._initialize_episode()
        if self.start_on_line > 0.0 and self._random.uniform() < self.start_on_line:
            self.physics.data.qpos[self._axis] = 0.0


class PointMassLineXEnv(_PointMassLineEnv):
    __doc__ = (
        """point_mass with the line x = 0 as the target (a paper teacher task).

    ## Description
    As ``easy`` but the distance is ``|x|``: any point on the line x = 0 is on target.
    ``start_on_line`` (default 0): the probability of an episode starting on the line, at rest.
"""
        + _MANUAL
    )
    target: ClassVar[str] = "line_x"
    _axis: ClassVar[int] = 0


class PointMassLineYEnv(_PointMassLineEnv):
    __doc__ = (
        """point_mass with the line y = 0 as the target (a paper teacher task).

    ## Description
    As ``easy`` but the distance is ``|y|``: any point on the line y = 0 is on target.
    ``start_on_line`` (default 0): the probability of an episode starting on the line, at rest.
"""
        + _MANUAL
    )
    target: ClassVar[str] = "line_y"
    _axis: ClassVar[int] = 1


__all__ = ["PointMassEnv", "PointMassLineXEnv", "PointMassLineYEnv", "PointMassOriginEnv"]
