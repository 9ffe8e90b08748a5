"""A fast Gymnasium environment over a dm_control suite domain.

dm_control's ``control.Environment`` spends most of a step in Python: named indexing,
observation dictionaries, ``TimeStep`` objects, numpy reward arithmetic on scalars. This
base class keeps dm_control's ``Physics`` (model loading, rendering) and its ``Task`` (the
episode initialisation, so resets draw the same random state for the same seed), but steps
MuJoCo directly on the raw ``MjModel``/``MjData`` with precomputed indices and computes
rewards on Python floats. Outputs are identical to dm_control's within float64 rounding.

The fast step reproduces dm_control's *legacy* step for the non-RK4 integrators (``mj_step2``,
``mj_step`` for the remaining sub-steps, ``mj_step1``), which is what the humanoid and
point_mass models use (Euler); a model with ``mjINT_RK4`` is refused at construction. It
skips the dm_control ``Task`` hooks around a step: ``before_step`` (for these tasks it only
sets the control, which the step writes directly), ``after_step`` (a no-op for them), and
``get_observation``/``get_reward``/``get_termination``, which the subclasses reimplement and
``tests/test_envs.py`` checks against dm_control over whole episodes.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from mompo_envs.rewards import check_margin

_OBS_DTYPES = (np.float32, np.float64)


def check_action_repeat(value: Any, name: str = "action_repeat") -> int:
    """``value`` as an int if it is an integer >= 1 (control steps per action), else ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1 (control steps per action), got {value!r}")
    return int(value)


class DmControlEnv(gym.Env, EzPickle):
    """Shared machinery of the suite's environments; see the subclasses for the user manual.

    Subclasses define ``_build`` (create physics and the dm_control task used for resets),
    ``_write_observation`` (fill ``self._obs64``), ``_reward`` (return reward and factors)
    and optionally ``_terminated``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 40}  # noqa: RUF012
    #: (name, size) of each observation field, in dm_control's order.
    observation_fields: ClassVar[tuple[tuple[str, int], ...]] = ()
    physics: Any  # a dm_control suite Physics, made by the subclass's ``_build``
    _task: Any  # the dm_control Task used for episode initialisation

    def __init__(
        self,
        *,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        camera_id: int | str = 0,
        flat_observation: bool = True,
        obs_dtype: Any = np.float32,
        action_repeat: int = 1,
        **kwargs: Any,
    ) -> None:
        if kwargs:
            raise TypeError(
                f"{type(self).__name__} got unexpected keyword argument(s) {sorted(kwargs)}; "
                f"allowed: {sorted(self.allowed_kwargs())}"
            )
        EzPickle.__init__(
            self,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_id=camera_id,
            flat_observation=flat_observation,
            obs_dtype=obs_dtype,
            action_repeat=action_repeat,
            **self._task_kwargs(),
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        for name, value in (("width", width), ("height", height)):
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value <= 0:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if not isinstance(flat_observation, (bool, np.bool_)):
            raise TypeError(f"flat_observation must be a bool, got {flat_observation!r}")
        try:
            dtype = np.dtype(obs_dtype)
        except TypeError:
            raise TypeError(f"obs_dtype must be np.float32 or np.float64, got {obs_dtype!r}") from None
        if dtype not in [np.dtype(d) for d in _OBS_DTYPES]:
            raise ValueError(f"obs_dtype must be np.float32 or np.float64, got {obs_dtype!r}")

        self.render_mode = render_mode
        self.action_repeat = check_action_repeat(action_repeat)
        self._control_steps = 0  # control steps since reset (the time limit counts these with action_repeat > 1)
        self._control_step_limit: int | None = None
        self.width, self.height, self.camera_id = int(width), int(height), camera_id
        self.flat_observation = bool(flat_observation)
        self.obs_dtype = dtype
        self._viewer: Any = None  # (figure, image) of render_mode="human"
        self._closed = False

        self._build()  # sets self.physics, self._task
        self._model = self.physics.model.ptr
        self._data = self.physics.data.ptr
        self._ctrl = self._data.ctrl  # a view: writing it sets the control
        # Counts of MuJoCo warnings (a view). A step that raises any count hit a PhysicsError.
        self._warnings = self.physics.data.warning.number
        if self._model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            raise ValueError(
                f"{type(self).__name__}: the fast step reproduces dm_control's legacy (non-RK4) step; this model uses RK4"
            )
        self._n_sub_steps = int(round(self.control_timestep / self._model.opt.timestep))
        nu = self._model.nu
        low = self._model.actuator_ctrlrange[:, 0].astype(np.float32)
        high = self._model.actuator_ctrlrange[:, 1].astype(np.float32)
        self.action_space = spaces.Box(low, high, shape=(nu,), dtype=np.float32)
        self._action_shape = (nu,)

        self._obs_size = sum(size for _, size in self.observation_fields)
        self._obs64 = np.zeros(self._obs_size, dtype=np.float64)
        self._slices = {}
        start = 0
        for name, size in self.observation_fields:
            self._slices[name] = slice(start, start + size)
            start += size
        if self.flat_observation:
            self.observation_space = spaces.Box(-np.inf, np.inf, shape=(self._obs_size,), dtype=dtype)
        else:
            self.observation_space = spaces.Dict(
                {name: spaces.Box(-np.inf, np.inf, shape=(size,), dtype=dtype) for name, size in self.observation_fields}
            )
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.control_timestep}
        self._random: np.random.RandomState | None = None  # shared with the dm_control task
        self._needs_reset = True

    # ------------------------------------------------------------------ subclass hooks
    control_timestep: ClassVar[float] = 0.025

    def _task_kwargs(self) -> dict[str, Any]:
        """The subclass's own keyword arguments, for pickling."""
        return {}

    @classmethod
    def allowed_kwargs(cls) -> set[str]:
        return {"render_mode", "width", "height", "camera_id", "flat_observation", "obs_dtype", "action_repeat"}

    def _build(self) -> None:
        raise NotImplementedError

    def _write_observation(self) -> None:
        raise NotImplementedError

    def _reward(self) -> tuple[float, dict[str, float]]:
        raise NotImplementedError

    def _terminated(self) -> bool:
        return False

    def _initialize_episode(self) -> None:
        """Set the initial state; default: the dm_control task's own ``initialize_episode``."""
        self._task.initialize_episode(self.physics)

    # ------------------------------------------------------------------ Gymnasium API
    def _observation(self):
        self._write_observation()
        return self._packed_observation()

    def _packed_observation(self):
        """The float64 buffer as the observation space's type (flat Box or Dict) and dtype."""
        if self.flat_observation:
            return self._obs64.astype(self.obs_dtype)
        return {name: self._obs64[sl].astype(self.obs_dtype) for name, sl in self._slices.items()}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if self._closed:
            raise RuntimeError(f"{type(self).__name__} was closed; make a new environment")
        if seed is not None or self._random is None:
            # reset(seed=s) reproduces dm_control's suite.load(..., task_kwargs={"random": s}).
            task_seed = seed if seed is not None else int(self.np_random.integers(2**31 - 1))
            self._random = np.random.RandomState(task_seed)
            self._task._random = self._random
        with self.physics.reset_context():
            self._initialize_episode()
        self._needs_reset = False
        self._control_steps = 0
        # Read once per episode: gymnasium.make sets the spec after construction.
        self._control_step_limit = self.max_control_steps if self.action_repeat > 1 else None
        return self._observation(), {}

    @property
    def max_control_steps(self) -> int | None:
        """The episode's time limit in control steps: the registered ``max_episode_steps`` of the id
        this env was made with (``gymnasium.make``; 1000 for the suite), or None for an env
        constructed directly."""
        spec = getattr(self, "spec", None)
        if spec is None:
            return None
        if spec.max_episode_steps is not None:
            return spec.max_episode_steps
        registered = gym.registry.get(spec.id)
        return None if registered is None else registered.max_episode_steps

    def step(self, action):
        """One agent step: the action held for ``action_repeat`` control steps, rewards summed.

        The repeat stops early at a termination or a physics error. With ``action_repeat`` > 1
        the env truncates itself when the episode reaches ``max_control_steps`` control steps
        (so Gymnasium's TimeLimit, which counts agent steps, never ends it first); ``info`` is
        that of the last control step.
        """
        if self._needs_reset:
            raise gym.error.ResetNeeded("Call reset() before step(): the episode has ended or never started.")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self._action_shape:
            action = self._check_action_shape(action)
        np.copyto(self._ctrl, action)
        m, d = self._model, self._data
        total, terminated, truncated = 0.0, False, False
        limit = self._control_step_limit
        for _ in range(self.action_repeat):
            warnings_before = self._warnings.tobytes()
            # dm_control's legacy step: finish the step begun by the last mj_step1, then keep
            # position/velocity-dependent quantities up to date for the observation.
            mujoco.mj_step2(m, d)
            if self._n_sub_steps > 1:
                mujoco.mj_step(m, d, self._n_sub_steps - 1)
            mujoco.mj_step1(m, d)
            self._control_steps += 1
            if self._warnings.tobytes() != warnings_before:
                obs, _, terminated, truncated, info = self._physics_error()
                return obs, total, terminated, truncated, info
            reward, info = self._reward()
            total += reward
            terminated = self._terminated()
            if terminated:
                break
            if limit is not None and self._control_steps >= limit:
                truncated = True
                break
        obs = self._observation()
        if terminated or truncated:
            self._needs_reset = True
        if self.render_mode == "human":
            self.render()
        return obs, total, terminated, truncated, info

    def _check_action_shape(self, action: np.ndarray) -> np.ndarray:
        if action.size == self._action_shape[0] and action.ndim <= 2:
            return action.reshape(self._action_shape)
        raise ValueError(
            f"{type(self).__name__}: action has shape {action.shape}, expected {self._action_shape} "
            f"(the action space is {self.action_space})"
        )

    def _physics_error(self):
        names = [name for name, count in zip(mujoco.mjtWarning.__members__, self._warnings, strict=False) if count > 0]
        message = (
            f"MuJoCo physics became invalid ({', '.join(names)}); the episode was ended. "
            f"Last control: {np.array2string(self._ctrl, precision=3)}"
        )
        self._needs_reset = True
        self._write_observation()
        np.nan_to_num(self._obs64, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
        return self._packed_observation(), 0.0, True, False, {"physics_error": message}

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gymnasium.make.")
            return None
        frame = self.physics.render(height=self.height, width=self.width, camera_id=self.camera_id)
        if self.render_mode == "human":
            self._show(frame)
            return None
        return frame

    def _show(self, frame: np.ndarray) -> None:
        try:
            import matplotlib.pyplot as plt
        except ImportError as err:  # pragma: no cover
            raise gym.error.DependencyNotInstalled("render_mode='human' needs matplotlib") from err
        if self._viewer is None:
            plt.ion()
            fig, ax = plt.subplots()
            ax.axis("off")
            self._viewer = (fig, ax.imshow(frame))
        self._viewer[1].set_data(frame)
        self._viewer[0].canvas.flush_events()
        plt.pause(1.0 / self.metadata["render_fps"])

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._viewer is not None:
            import matplotlib.pyplot as plt

            plt.close(self._viewer[0])
            self._viewer = None
        physics = getattr(self, "physics", None)
        if physics is not None:
            physics.free()

    # ------------------------------------------------------------------ state snapshots
    def get_state(self) -> dict[str, Any]:
        """A snapshot of everything the next steps and resets depend on: MuJoCo's full physics state
        (positions, velocities, warm start, controls, time), the episode's step count and whether it
        needs a reset, and the random states of resets (dm_control's task RNG and Gymnasium's
        ``np_random``). :meth:`set_state` on an env made with the same arguments continues exactly
        as this one would (``tests/test_envs.py`` checks it); pickling the env carries it too."""
        if self._closed:
            raise RuntimeError(f"{type(self).__name__} was closed; its state is gone")
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.empty(mujoco.mj_stateSize(self._model, spec), dtype=np.float64)
        mujoco.mj_getState(self._model, self._data, physics, spec)
        return {
            "physics": physics,
            "control_steps": self._control_steps,
            "needs_reset": self._needs_reset,
            "control_step_limit": self._control_step_limit,
            "task_random": None if self._random is None else self._random.get_state(),
            "np_random": None if self._np_random is None else self._np_random.bit_generator.state,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`get_state` snapshot (of an env of the same class and model)."""
        if self._closed:
            raise RuntimeError(f"{type(self).__name__} was closed; make a new environment")
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.asarray(state["physics"], dtype=np.float64)
        expected = mujoco.mj_stateSize(self._model, spec)
        if physics.shape != (expected,):
            raise ValueError(
                f"{type(self).__name__}.set_state: the physics state has shape {physics.shape}, this model's has "
                f"({expected},): a snapshot of another environment"
            )
        mujoco.mj_setState(self._model, self._data, physics, spec)
        mujoco.mj_step1(self._model, self._data)  # positions and velocities derived, as after each step
        self._control_steps = int(state["control_steps"])
        self._needs_reset = bool(state["needs_reset"])
        self._control_step_limit = state["control_step_limit"]
        if state["task_random"] is None:
            self._random = None
        else:
            self._random = np.random.RandomState()
            self._random.set_state(state["task_random"])
            self._task._random = self._random
        if state["np_random"] is not None:
            generator = np.random.Generator(getattr(np.random, state["np_random"]["bit_generator"])())
            generator.bit_generator.state = state["np_random"]
            self._np_random = generator

    def __getstate__(self) -> dict[str, Any]:
        """EzPickle's constructor arguments plus :meth:`get_state`: an unpickled env is a copy, mid-episode included."""
        data = EzPickle.__getstate__(self)
        data["_spec"] = self.spec  # set by gymnasium.make: the time limit of max_control_steps
        if not self._closed:
            data["_env_state"] = self.get_state()
        return data

    def __setstate__(self, data: dict[str, Any]) -> None:
        data = dict(data)
        state, spec = data.pop("_env_state", None), data.pop("_spec", None)
        EzPickle.__setstate__(self, data)
        self.spec = spec
        if state is not None:
            self.set_state(state)

    # ------------------------------------------------------------------ helpers
    def observation_index(self) -> dict[str, slice]:
        """Where each dm_control observation field lies in the flat observation vector."""
        return dict(self._slices)


__all__ = ["DmControlEnv", "check_margin"]
