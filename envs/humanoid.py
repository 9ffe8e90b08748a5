"""dm_control's humanoid as Gymnasium environments: stand, walk, and walk from upright."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from dm_control.suite import humanoid as dmc_humanoid

from mompo_envs.base import DmControlEnv
from mompo_envs.rewards import (
    check_margin,
    gaussian_interval,
    gaussian_lower_bound,
    linear_lower_bound,
    small_control,
)

STAND_HEIGHT = 1.4  # dm_control's _STAND_HEIGHT
UPRIGHT_BOUND = 0.9
DEFAULT_STAND_MARGIN = STAND_HEIGHT / 4
DEFAULT_UPRIGHT_MARGIN = 1.9
WALK_SPEED = 1.0
DEFAULT_WALK_MARGIN = WALK_SPEED
DONT_MOVE_MARGIN = 2.0
DEFAULT_HEAD_HEIGHT_THRESHOLD = 1.0
UPRIGHT_START_ROOT_HEIGHT = 1.5
UPRIGHT_START_JOINT_NOISE = 0.01  # radians, uniform, on every hinge joint

_EXTREMITIES = ("left_hand", "left_foot", "right_hand", "right_foot")

_MANUAL = """
    ## Observation space
    ``flat_observation=True`` (default): a ``Box(-inf, inf, (67,))`` in dm_control's key order.
    ``flat_observation=False``: a ``Dict`` with the same keys (scalars have shape ``(1,)``).

    | indices | key | meaning |
    |---|---|---|
    | 0-20 | ``joint_angles`` | hinge joint angles, ``qpos[7:]`` (rad) |
    | 21 | ``head_height`` | world z of the head (m) |
    | 22-33 | ``extremities`` | left hand, left foot, right hand, right foot, each (x, y, z) relative to the torso, in the torso frame (m) |
    | 34-36 | ``torso_vertical`` | the torso frame's z-row (zx, zy, zz); zz is ``torso_upright`` |
    | 37-39 | ``com_velocity`` | centre-of-mass linear velocity (m/s) |
    | 40-66 | ``velocity`` | ``qvel``: root linear (3), root angular (3), joints (21) |

    ## Action space
    ``Box(-1, 1, (21,))``: one torque command per actuator (dm_control's order). Values
    outside the bounds are passed to MuJoCo (which clamps them) and count in the control cost,
    exactly as in dm_control.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``stand_margin`` | 0.35 (= 1.4/4) | gaussian margin of the head-height factor; 0 = indicator ``head_height >= 1.4`` |
    | ``upright_margin`` | 1.9 | linear margin of the upright factor; 0 = indicator ``torso_upright >= 0.9`` |
    | ``render_mode`` | None | ``"rgb_array"`` or ``"human"`` |
    | ``width``, ``height`` | 320, 240 | render size in pixels |
    | ``camera_id`` | 0 | MuJoCo camera (0 and 1 track the torso; -1 is the free camera) |
    | ``flat_observation`` | True | flat Box or Dict observation |
    | ``obs_dtype`` | np.float32 | or np.float64 (exactly dm_control's values) |
    | ``action_repeat`` | 1 | control steps each action is held for (rewards summed; the 1000-step limit counts control steps) |

    Margins must be finite and >= 0. Physics runs at 0.005 s with 5 sub-steps: one step is
    0.025 s, ``render_fps`` is 40, an episode is 1000 steps (25 s) when made with
    ``gymnasium.make``.

    ## Physics errors
    If MuJoCo reports an invalid state (a NaN action, exploding velocities), the episode
    ends with ``terminated=True``, reward 0 and the message in ``info["physics_error"]``;
    the next ``reset()`` starts a fresh episode.

    ## Version History
    * v0: initial version (mompo-sb3 0.1.0). mompo-sb3 0.2.0 added the ``action_repeat``
      argument; its default (1) leaves every output unchanged.
"""


class HumanoidEnv(DmControlEnv):
    """Base for the humanoid tasks: observation, reward factors, margins."""

    control_timestep: ClassVar[float] = 0.025
    observation_fields: ClassVar[tuple[tuple[str, int], ...]] = (
        ("joint_angles", 21),
        ("head_height", 1),
        ("extremities", 12),
        ("torso_vertical", 3),
        ("com_velocity", 3),
        ("velocity", 27),
    )
    _move_speed: ClassVar[float] = 0.0
    _extra_kwargs: ClassVar[tuple[str, ...]] = ("stand_margin", "upright_margin")

    def __init__(
        self,
        stand_margin: float = DEFAULT_STAND_MARGIN,
        upright_margin: float = DEFAULT_UPRIGHT_MARGIN,
        **kwargs: Any,
    ) -> None:
        self.stand_margin = check_margin("stand_margin", stand_margin)
        self.upright_margin = check_margin("upright_margin", upright_margin)
        super().__init__(**kwargs)

    @classmethod
    def allowed_kwargs(cls) -> set[str]:
        return super().allowed_kwargs() | set(cls._extra_kwargs)

    def _task_kwargs(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self._extra_kwargs}

    def _build(self) -> None:
        self.physics = dmc_humanoid.Physics.from_xml_string(*dmc_humanoid.get_model_and_assets())
        self._task = dmc_humanoid.Humanoid(move_speed=self._move_speed, pure_state=False, random=0)
        model = self.physics.model.ptr
        body = model.body
        self._torso = body("torso").id
        self._head = body("head").id
        self._limbs = np.array([body(name).id for name in _EXTREMITIES])
        sensor = model.sensor("torso_subtreelinvel")
        self._com_vel = slice(int(sensor.adr[0]), int(sensor.adr[0]) + 3)
        d = self.physics.data.ptr
        self._qpos, self._qvel, self._xpos, self._xmat, self._sensordata = d.qpos, d.qvel, d.xpos, d.xmat, d.sensordata

    def _write_observation(self) -> None:
        obs = self._obs64
        xpos, xmat = self._xpos, self._xmat
        torso_frame = xmat[self._torso].reshape(3, 3)
        obs[0:21] = self._qpos[7:]
        obs[21] = xpos[self._head, 2]
        torso_pos = xpos[self._torso]
        # One vector-matrix product per limb, as dm_control computes them: bitwise parity on every CPU (a batched
        # [4, 3] @ [3, 3] matmul rounded 1e-17 differently on an AVX2-only CPU).
        for k, limb in enumerate(self._limbs):
            obs[22 + 3 * k : 25 + 3 * k] = (xpos[limb] - torso_pos).dot(torso_frame)
        obs[34:37] = xmat[self._torso, 6:9]
        obs[37:40] = self._sensordata[self._com_vel]
        obs[40:67] = self._qvel

    def _stand_factors(self) -> tuple[float, float, float]:
        head_height = float(self._xpos[self._head, 2])
        standing = gaussian_lower_bound(head_height, STAND_HEIGHT, self.stand_margin)
        upright = linear_lower_bound(float(self._xmat[self._torso, 8]), UPRIGHT_BOUND, self.upright_margin)
        return standing, upright, small_control(self._ctrl)

    def _reward(self) -> tuple[float, dict[str, float]]:
        standing, upright, control = self._stand_factors()
        vx, vy = self._sensordata[self._com_vel.start], self._sensordata[self._com_vel.start + 1]
        dont_move = (
            gaussian_interval(float(vx), 0.0, 0.0, DONT_MOVE_MARGIN) + gaussian_interval(float(vy), 0.0, 0.0, DONT_MOVE_MARGIN)
        ) / 2.0
        reward = control * (standing * upright) * dont_move
        return reward, {"standing": standing, "upright": upright, "small_control": control, "dont_move": dont_move}


class HumanoidStandEnv(HumanoidEnv):
    __doc__ = (
        """dm_control's ``humanoid`` ``stand`` task.

    ## Description
    A 21-joint humanoid must get its head above 1.4 m with an upright torso and stay still.

    ## Rewards
    ``reward = small_control * standing * upright * dont_move``, each factor in [0, 1]
    (reported per step in ``info``): ``standing`` = tolerance(head_height, (1.4, inf),
    margin=stand_margin, gaussian); ``upright`` = tolerance(torso_upright, (0.9, inf),
    margin=upright_margin, linear); ``small_control`` = (4 + mean_i (1 - u_i^2)_+) / 5;
    ``dont_move`` = mean over x, y of tolerance(com_velocity, margin=2, gaussian).

    ## Starting state
    dm_control's: hinge joints uniform in their limits, a random root orientation, root at
    z = 1.5, redrawn until nothing touches. The body then falls. ``reset(seed=s)`` gives the
    same state as ``dm_control.suite.load("humanoid", "stand", task_kwargs={"random": s})``.

    ## Episode end
    Truncation at 1000 steps (the TimeLimit of ``gymnasium.make``); no termination except
    on a physics error.
"""
        + _MANUAL
    )


class HumanoidWalkEnv(HumanoidEnv):
    __doc__ = (
        """dm_control's ``humanoid`` ``walk`` task.

    ## Description
    The humanoid must stand (as in stand) and move its centre of mass horizontally at
    1 m/s or more.

    ## Rewards
    ``reward = small_control * standing * upright * (5 * move + 1) / 6`` with ``move`` =
    tolerance(|com_velocity_xy|, (1, inf), margin=walk_margin, linear). Factors in ``info``.

    ## Starting state
    As dm_control's (see ``HumanoidStandEnv``); ``reset(seed=s)`` matches
    ``suite.load("humanoid", "walk", task_kwargs={"random": s})``.

    ## Episode end
    Truncation at 1000 steps; no termination except on a physics error.

    Extra argument: ``walk_margin`` (default 1 = the walk speed); 0 makes ``move`` the
    indicator ``|com_velocity_xy| >= 1``.
"""
        + _MANUAL
    )

    _move_speed: ClassVar[float] = WALK_SPEED
    _extra_kwargs: ClassVar[tuple[str, ...]] = ("stand_margin", "upright_margin", "walk_margin")

    def __init__(self, walk_margin: float = DEFAULT_WALK_MARGIN, **kwargs: Any) -> None:
        self.walk_margin = check_margin("walk_margin", walk_margin)
        super().__init__(**kwargs)

    def _reward(self) -> tuple[float, dict[str, float]]:
        standing, upright, control = self._stand_factors()
        start = self._com_vel.start
        speed = math.hypot(float(self._sensordata[start]), float(self._sensordata[start + 1]))
        move = linear_lower_bound(speed, WALK_SPEED, self.walk_margin)
        move = (5.0 * move + 1.0) / 6.0
        reward = control * (standing * upright) * move
        return reward, {"standing": standing, "upright": upright, "small_control": control, "move": move}


class HumanoidWalkUprightTerminatingEnv(HumanoidWalkEnv):
    __doc__ = (
        """Humanoid walk that starts standing and ends when the head falls (the paper's walk-teacher task).

    ## Description
    The walk reward, but episodes start from the standing pose and terminate as soon as the
    head drops below ``head_height_threshold``, so a policy learns to walk from upright but
    never to get up (that is the stand teacher's skill).

    ## Rewards
    As ``HumanoidWalkEnv``.

    ## Starting state
    Identity root orientation, root at z = 1.5 (head at about 1.69 m, feet 0.21 m above the
    floor), hinge joints uniform in +-0.01 rad; redrawn until nothing touches. Zero velocity.

    ## Episode end
    Termination (discount 0) when ``head_height < head_height_threshold`` after a step;
    truncation at 1000 steps. With zero action the head passes 1.0 m after about 1 s.

    Extra arguments: ``walk_margin`` (default 1), ``head_height_threshold`` (default 1.0 m,
    must lie in (0, 1.69): the start must not terminate).
"""
        + _MANUAL
    )

    _extra_kwargs: ClassVar[tuple[str, ...]] = ("stand_margin", "upright_margin", "walk_margin", "head_height_threshold")

    def __init__(self, head_height_threshold: float = DEFAULT_HEAD_HEIGHT_THRESHOLD, **kwargs: Any) -> None:
        try:
            threshold = float(head_height_threshold)
        except (TypeError, ValueError):
            raise TypeError(f"head_height_threshold must be a number in (0, 1.69), got {head_height_threshold!r}") from None
        if not 0.0 < threshold < 1.69:
            raise ValueError(
                f"head_height_threshold must lie in (0, 1.69) metres (the standing head height is 1.69), got {threshold!r}"
            )
        self.head_height_threshold = threshold
        super().__init__(**kwargs)

    def _initialize_episode(self) -> None:
        physics, random = self.physics, self._random
        qpos = physics.data.qpos
        while True:
            qpos[:] = 0.0
            qpos[2] = UPRIGHT_START_ROOT_HEIGHT
            qpos[3] = 1.0  # identity quaternion (w, x, y, z)
            qpos[7:] = random.uniform(-UPRIGHT_START_JOINT_NOISE, UPRIGHT_START_JOINT_NOISE, size=qpos.shape[0] - 7)
            physics.data.qvel[:] = 0.0
            physics.after_reset()
            if physics.data.ncon == 0:
                break
        self._task.after_step(physics)

    def _terminated(self) -> bool:
        return bool(self._xpos[self._head, 2] < self.head_height_threshold)
