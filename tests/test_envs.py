"""The task suite: parity with dm_control, reward knobs, episode ends, robustness, API checks."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from dm_control import suite
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv

import mompo_envs
from mompo_envs import DM_CONTROL_TWIN, ENV_IDS

ALL_IDS = list(ENV_IDS)
TWINNED = [env_id for env_id, twin in DM_CONTROL_TWIN.items() if twin is not None]


def flat(observation) -> np.ndarray:
    return np.concatenate([np.ravel(v) for v in observation.values()])


@pytest.mark.parametrize("env_id", TWINNED)
def test_parity_with_dm_control_whole_episode(env_id):
    domain, task = DM_CONTROL_TWIN[env_id]
    env = gym.make(env_id, obs_dtype=np.float64)
    ref = suite.load(domain, task, task_kwargs={"random": 7})
    obs, _ = env.reset(seed=7)
    assert np.abs(obs - flat(ref.reset().observation)).max() == 0.0  # the same MuJoCo state, copied
    rng = np.random.default_rng(1)
    worst_obs = worst_reward = 0.0
    for t in range(1000):
        action = rng.uniform(-1, 1, env.action_space.shape)
        obs, reward, terminated, truncated, _ = env.step(action)
        ts = ref.step(action)
        worst_obs = max(worst_obs, float(np.abs(obs - flat(ts.observation)).max()))
        worst_reward = max(worst_reward, abs(reward - ts.reward))
        # As the README states: the same physics (difference 0.0), rewards within float64 rounding.
        assert worst_obs <= 1e-12 and worst_reward <= 1e-15, (t, worst_obs, worst_reward)
        assert not terminated
        assert truncated == (t == 999) == ts.last()


@pytest.mark.parametrize("env_id", ["mompo/point_mass-line-x-v0", "mompo/point_mass-line-y-v0"])
def test_line_tasks_share_dynamics_and_use_axis_distance(env_id):
    axis = 0 if env_id.endswith("line-x-v0") else 1
    env = gym.make(env_id, obs_dtype=np.float64)
    ref = suite.load("point_mass", "easy", task_kwargs={"random": 3})
    obs, _ = env.reset(seed=3)
    assert np.allclose(obs, flat(ref.reset().observation), atol=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(200):
        action = rng.uniform(-1, 1, 2)
        obs, reward, _, _, info = env.step(action)
        ts = ref.step(action)
        assert np.allclose(obs, flat(ts.observation), atol=1e-12)
        distance = abs(obs[axis])
        near = 1.0 if distance <= 0.015 else np.exp(-0.5 * ((distance - 0.015) / 0.015 * np.sqrt(-2 * np.log(0.1))) ** 2)
        control = (4 + np.mean(np.where(np.abs(action) < 1, 1 - action**2, 0))) / 5
        assert info["distance"] == pytest.approx(distance, abs=1e-12)
        assert reward == pytest.approx(near * control, rel=1e-9, abs=1e-300)


def test_line_reward_is_high_on_the_line_far_from_origin():
    env = gym.make("mompo/point_mass-line-x-v0").unwrapped
    env.reset(seed=0)
    env.physics.data.qpos[:] = [0.0, 0.25]
    env.physics.forward()
    _, reward, _, _, info = env.step(np.zeros(2))
    assert info["near"] == 1.0 and reward == pytest.approx(1.0)


def test_zero_margins_give_indicator_factors():
    env = gym.make("mompo/humanoid-walk-v0", stand_margin=0, upright_margin=0, walk_margin=0)
    env.reset(seed=0)
    seen = {"standing": set(), "upright": set(), "move": set()}
    for _ in range(300):
        _, _, _, _, info = env.step(env.action_space.sample())
        for key in seen:
            seen[key].add(info[key])
    assert seen["standing"] <= {0.0, 1.0}
    assert seen["upright"] <= {0.0, 1.0}
    assert seen["move"] <= {1 / 6, 1.0}  # (5 * indicator + 1) / 6
    # With default margins the same factors take intermediate values.
    env = gym.make("mompo/humanoid-walk-v0")
    env.reset(seed=0)
    values = {env.step(env.action_space.sample())[4]["upright"] for _ in range(100)}
    assert any(0.0 < v < 1.0 for v in values)


def test_upright_start_has_no_contacts_and_zero_action_terminates():
    env = gym.make("mompo/humanoid-walk-upright-terminating-v0")
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        physics = env.unwrapped.physics
        assert physics.data.ncon == 0
        assert obs[21] == pytest.approx(1.69, abs=0.02)  # head height
        assert obs[36] == pytest.approx(1.0, abs=1e-3)  # torso upright
    for t in range(1000):  # noqa: B007  (t is read after the loop)
        obs, _, terminated, truncated, _ = env.step(np.zeros(21))
        if terminated:
            break
    assert terminated and not truncated
    assert obs[21] < env.unwrapped.head_height_threshold
    assert 20 <= t <= 200  # about 1 s at 40 steps/s
    with pytest.raises(gym.error.ResetNeeded):
        env.unwrapped.step(np.zeros(21))


@pytest.mark.parametrize("env_id", ["mompo/point_mass-origin-v0", "mompo/humanoid-stand-v0"])
def test_truncation_at_1000_steps(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    n_act = env.action_space.shape[0]
    for t in range(1000):
        _, _, terminated, truncated, _ = env.step(np.zeros(n_act))
        assert not terminated
        assert truncated == (t == 999)


@pytest.mark.parametrize("env_id", ["mompo/point_mass-origin-v0", "mompo/humanoid-stand-v0"])
def test_physics_error_ends_episode_and_reset_recovers(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    n_act = env.action_space.shape[0]
    obs, reward, terminated, truncated, info = env.step(np.full(n_act, np.nan))
    assert terminated and not truncated and reward == 0.0
    assert "physics_error" in info and "BADCTRL" in info["physics_error"]
    assert np.all(np.isfinite(obs))
    obs, _ = env.reset()
    obs, reward, terminated, _, info = env.step(np.zeros(n_act))
    assert not terminated and "physics_error" not in info and np.isfinite(reward)


def test_exploding_velocity_is_a_physics_error():
    env = gym.make("mompo/humanoid-stand-v0")
    env.reset(seed=0)
    env.unwrapped.physics.data.qvel[:] = 1e12
    _, reward, terminated, _, info = env.step(np.zeros(21))
    assert terminated and reward == 0.0 and "physics_error" in info


def test_wrong_action_shape_is_a_clear_error():
    env = gym.make("mompo/point_mass-origin-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3,\), expected \(2,\)"):
        env.step(np.zeros(3))


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_gymnasium_and_sb3_env_checkers(env_id):
    gym_check_env(gym.make(env_id).unwrapped, skip_render_check=True)
    sb3_check_env(gym.make(env_id).unwrapped)


def test_dict_observation_keeps_dm_control_keys():
    env = gym.make("mompo/humanoid-stand-v0", flat_observation=False, obs_dtype=np.float64)
    obs, _ = env.reset(seed=2)
    ref = suite.load("humanoid", "stand", task_kwargs={"random": 2}).reset().observation
    assert set(obs) == set(ref)
    for key, value in ref.items():
        assert obs[key].shape == np.atleast_1d(value).shape
        assert np.allclose(obs[key], value)
    assert env.unwrapped.observation_index()["head_height"] == slice(21, 22)
    gym_check_env(env.unwrapped, skip_render_check=True)


def test_default_dtype_is_float32():
    env = gym.make("mompo/humanoid-stand-v0")
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.dtype == np.float32


def test_pickle_and_subproc_vec_env():
    env = gym.make("mompo/humanoid-walk-upright-terminating-v0", head_height_threshold=0.9)
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    assert clone.head_height_threshold == 0.9
    a, _ = clone.reset(seed=4)
    b, _ = env.reset(seed=4)
    assert np.array_equal(a, b)
    vec = make_vec_env("mompo_envs:mompo/point_mass-line-y-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    try:
        obs = vec.reset()
        assert obs.shape == (2, 4)
        obs, rewards, dones, infos = vec.step(np.zeros((2, 2)))
        assert rewards.shape == (2,) and "near" in infos[0]
    finally:
        vec.close()


def _rollout(env, actions):
    """(observations, rewards, ends) of stepping ``actions``, resetting (unseeded) at each episode's end."""
    out = []
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        out.append((obs.copy(), reward, terminated, truncated))
        if terminated or truncated:
            out.append((env.reset()[0].copy(), 0.0, False, False))
    return out


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("mompo/point_mass-line-x-v0", {}),
        ("mompo/humanoid-walk-upright-terminating-v0", {"action_repeat": 2}),
    ],
)
@pytest.mark.parametrize("how", ["set_state", "pickle"])
def test_state_snapshot_continues_exactly(env_id, kwargs, how):
    """A snapshot taken mid-episode, restored in a fresh env (or unpickled), gives the same steps, time
    limit and episode ends, and the same unseeded resets after them, as the env it was taken from."""
    rng = np.random.default_rng(0)
    env = gym.make(env_id, **kwargs)
    env.reset(seed=3)
    low, high = env.action_space.low, env.action_space.high
    _rollout(env, rng.uniform(low, high, size=(37, *low.shape)))
    snapshot = env.unwrapped.get_state()
    if how == "pickle":
        clone = pickle.loads(pickle.dumps(env))
    else:
        clone = gym.make(env_id, **kwargs)
        clone.reset(seed=99)  # another episode, another RNG: all of it is replaced
        clone.unwrapped.set_state(snapshot)
        _set_elapsed(clone, _get_elapsed(env))  # gymnasium's TimeLimit keeps its own count of the episode's steps
    actions = rng.uniform(low, high, size=(1100, *low.shape))
    ours, theirs = _rollout(env, actions), _rollout(clone, actions)
    assert len(ours) == len(theirs) and any(end[2] or end[3] for end in ours)
    for a, b in zip(ours, theirs, strict=True):
        assert np.array_equal(a[0], b[0]) and a[1:] == b[1:]


def _wrappers(env):
    while isinstance(env, gym.Wrapper):
        yield env
        env = env.env


def _get_elapsed(env):
    return next(w._elapsed_steps for w in _wrappers(env) if isinstance(w, gym.wrappers.TimeLimit))


def _set_elapsed(env, value):
    next(w for w in _wrappers(env) if isinstance(w, gym.wrappers.TimeLimit))._elapsed_steps = value


def test_set_state_of_another_model_is_refused():
    state = gym.make("mompo/point_mass-origin-v0").unwrapped
    state.reset(seed=0)
    humanoid = gym.make("mompo/humanoid-stand-v0").unwrapped
    humanoid.reset(seed=0)
    with pytest.raises(ValueError, match="snapshot of another environment"):
        humanoid.set_state(state.get_state())


@pytest.mark.parametrize("env_id", ["mompo/point_mass-origin-v0", "mompo/humanoid-stand-v0"])
def test_render_shape_and_fps(env_id):
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0
    expected_fps = 40 if "humanoid" in env_id else 50
    assert env.unwrapped.metadata["render_fps"] == pytest.approx(expected_fps)
    env.close()
    env.close()  # idempotent


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"stand_margin": -0.1}, "stand_margin must be a finite number >= 0"),
        ({"upright_margin": float("nan")}, "upright_margin"),
        ({"walk_margin": -1}, "walk_margin"),
        ({"head_height_threshold": 2.0}, r"head_height_threshold must lie in \(0, 1.69\)"),
        ({"render_mode": "video"}, "render_mode must be one of"),
        ({"obs_dtype": np.int32}, "obs_dtype must be np.float32 or np.float64"),
        ({"width": 0}, "width must be a positive integer"),
        ({"bogus": 1}, r"unexpected keyword argument\(s\) \['bogus'\]; allowed"),
    ],
)
# gym.make warns about an unknown render_mode before our env refuses it: the refusal is what is tested
@pytest.mark.filterwarnings("ignore:.*render_mode='video'.*:UserWarning")
def test_bad_arguments_are_named(kwargs, message):
    with pytest.raises((ValueError, TypeError), match=message):
        gym.make("mompo/humanoid-walk-upright-terminating-v0", **kwargs)


def test_stand_task_refuses_walk_margin():
    with pytest.raises(TypeError, match="walk_margin"):
        gym.make("mompo/humanoid-stand-v0", walk_margin=1.0)


def test_import_free_make_and_registration():
    env = gym.make("mompo_envs:mompo/point_mass-origin-v0")
    assert isinstance(env.unwrapped, mompo_envs.PointMassOriginEnv)
    assert env.spec.max_episode_steps == 1000
