"""MOMPO as an SB3 algorithm: conformance, persistence, bad input, learning."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from helpers import SMALL, params_of, same_params, small_model
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

from mompo_sb3 import MOMPO, NonFiniteError, ValueObjective
from mompo_teachers.train import evaluate


# ------------------------------------------------------------------ usage
def test_learn_logs_and_predicts_the_mean():
    model = small_model(seed=0, verbose=0)
    model.learn(200)
    assert model._n_updates > 0
    keys = set(model.logger.name_to_value)
    for key in ("train/critic_loss", "train/policy_loss", "train/kl_mean", "train/kl_stddev", "train/alpha_mean",
                "train/task/temperature", "train/task/kl_q_rel", "train/task/q_mean", "train/action_penalty/temperature"):  # fmt: skip
        assert key in keys, key
    assert all(len(k) <= 36 for k in keys)
    obs = model.get_env().reset()
    action, _ = model.predict(obs, deterministic=True)
    mean, _ = model.policy.distribution(model.policy.obs_to_tensor(obs)[0])
    low, high = model.action_space.low, model.action_space.high
    expected = np.clip(low + 0.5 * (mean.detach().numpy() + 1) * (high - low), low, high)
    np.testing.assert_allclose(action, expected, rtol=1e-6)
    action2, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(action, action2)


def test_same_seed_same_parameters_different_seed_differs():
    # As in SB3, seeding happens at construction: build and train each model in turn.
    a = small_model(seed=3).learn(150)
    b = small_model(seed=3).learn(150)
    c = small_model(seed=4).learn(150)
    assert same_params(params_of(a), params_of(b))
    assert not same_params(params_of(a), params_of(c))


def test_save_load_round_trip(tmp_path):
    model = small_model(seed=0)
    model.learn(120)
    model.save(tmp_path / "m")
    loaded = MOMPO.load(tmp_path / "m", env=gym.make("Pendulum-v1"))
    assert same_params(params_of(model), params_of(loaded))
    obs = np.random.default_rng(0).uniform(-1, 1, (5, 3)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    assert [o.epsilon for o in loaded.objectives] == [o.epsilon for o in model.objectives]
    import zipfile

    with zipfile.ZipFile(tmp_path / "m.zip") as archive:
        assert {"actor.optimizer.pth", "critic.optimizer.pth", "policy.dual_optimizer.pth"} <= set(archive.namelist())
    for ours, theirs in ((model.actor.optimizer, loaded.actor.optimizer), (model.critic.optimizer, loaded.critic.optimizer),
                         (model.policy.dual_optimizer, loaded.policy.dual_optimizer)):  # fmt: skip
        mine, other = ours.state_dict()["state"], theirs.state_dict()["state"]
        assert mine.keys() == other.keys() and len(mine) > 0
        for key in mine:
            assert th.equal(mine[key]["exp_avg"], other[key]["exp_avg"])
            assert th.equal(mine[key]["exp_avg_sq"], other[key]["exp_avg_sq"])
    assert th.equal(loaded.policy.duals.temperature_parameter, model.policy.duals.temperature_parameter)
    # get/set_parameters round trip
    fresh = small_model(seed=9)
    fresh.set_parameters(model.get_parameters())
    assert same_params(params_of(model), params_of(fresh))


def test_resume_is_exactly_an_uninterrupted_run(tmp_path):
    straight = small_model(seed=5)
    straight.learn(300)

    first = small_model(seed=5)
    first.learn(150)
    first.save(tmp_path / "half")
    first.save_replay_buffer(tmp_path / "half_buffer")
    env = first.get_env()  # the same env continues (its state is not in the zip)
    del first
    resumed = MOMPO.load(tmp_path / "half", env=env, force_reset=False)
    resumed.load_replay_buffer(tmp_path / "half_buffer")
    resumed.learn(150, reset_num_timesteps=False)
    assert resumed.num_timesteps == straight.num_timesteps
    assert resumed._n_updates == straight._n_updates
    assert same_params(params_of(straight), params_of(resumed))


def test_multi_env_gradient_steps_minus_one_and_callbacks(tmp_path):
    vec = make_vec_env("Pendulum-v1", n_envs=2, seed=0)
    model = small_model(vec, seed=0, train_freq=4, gradient_steps=-1)
    eval_cb = EvalCallback(make_vec_env("Pendulum-v1", n_envs=1, seed=1), eval_freq=50, n_eval_episodes=1,
                           log_path=str(tmp_path / "eval"))  # fmt: skip
    ckpt_cb = CheckpointCallback(save_freq=100, save_path=str(tmp_path / "ckpt"), name_prefix="mompo")
    model.learn(400, callback=[eval_cb, ckpt_cb])
    assert model.num_timesteps == 400
    # Rounds of 4 vec steps x 2 envs = 8 transitions; gradient_steps=-1: 8 updates per round once
    # num_timesteps > learning_starts (50), i.e. from the 7th round (56 steps) to the 50th.
    assert model._n_updates == (50 - 6) * 8
    assert (tmp_path / "eval" / "evaluations.npz").exists()
    assert list((tmp_path / "ckpt").glob("mompo_*_steps.zip"))
    mean_return, _ = evaluate_policy(model, vec, n_eval_episodes=2)
    assert np.isfinite(mean_return)


def test_episode_train_freq_n_steps_and_tensorboard(tmp_path):
    model = small_model(seed=0, train_freq=(1, "episode"), n_steps=3, tensorboard_log=str(tmp_path / "tb"))
    model.learn(450, progress_bar=False)
    assert model._n_updates >= 2
    assert list((tmp_path / "tb").rglob("events.out.tfevents*"))


def test_set_env_and_dict_observations():
    class DictObs(gym.ObservationWrapper):
        def __init__(self, env):
            super().__init__(env)
            self.observation_space = spaces.Dict({"state": env.observation_space})

        def observation(self, obs):
            return {"state": obs}

    model = MOMPO("MultiInputPolicy", DictObs(gym.make("Pendulum-v1")), n_steps=1, **{**SMALL, "seed": 0})
    model.learn(100)
    model.set_env(DictObs(gym.make("Pendulum-v1")))
    model.learn(60, reset_num_timesteps=False)
    assert model.num_timesteps == 160


class VectorRewardPendulum(gym.Wrapper):
    """Pendulum with info['vector_reward'] = (reward, -|action|) (mo-gymnasium's convention)."""

    def __init__(self, length=2):
        super().__init__(gym.make("Pendulum-v1"))
        self.length = length

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["vector_reward"] = np.array([reward, -abs(float(action[0]))][: self.length] + [0.0] * (self.length - 2))
        return obs, reward, terminated, truncated, info


def test_vector_reward_objectives_get_their_own_heads():
    model = MOMPO("MlpPolicy", VectorRewardPendulum(), epsilon=None, vector_rewards={"swing": 0.1, "effort": 0.05},
                  **{**SMALL, "seed": 0})  # fmt: skip
    assert model.policy.critic.n_heads == 2
    model.learn(150)
    assert "train/effort/temperature" in model.logger.name_to_value
    sample = model.replay_buffer.sample(4)
    assert sample.rewards.shape == (4, 3)
    np.testing.assert_allclose(sample.rewards[:, 0], sample.rewards[:, 1])  # env reward == vector[0] here


def test_vector_reward_of_wrong_length_is_refused():
    model = MOMPO("MlpPolicy", VectorRewardPendulum(length=3), vector_rewards=[0.1, 0.1], **{**SMALL, "seed": 0})
    with pytest.raises(ValueError, match="has length 3, expected 2"):
        model.learn(60)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"epsilon": 0.0}, r"objective 'task' is 0.0; allowed: 0 < epsilon < log\(N\) = 2.079"),
        ({"epsilon": 3.5}, "objective 'task' is 3.5"),
        ({"action_penalty_epsilon": -1e-3}, "objective 'action_penalty'"),
        ({"init_temperature": -1.0}, "init_temperature must be a finite number > 0"),
        ({"policy_kwargs": {"v_min": 10.0, "v_max": 10.0}}, "v_min must be < v_max"),
        ({"policy_kwargs": {"v_max": "100"}}, r"policy_kwargs v_max='100' must be a number"),
        ({"tau": 0.0}, r"tau must lie in \(0, 1\]"),
        ({"vector_rewards": {"task": 0.1}}, r"objective names must be unique, got \['task', 'task'"),
        ({"compile": "all"}, r"compile must be one of \('none', 'target', 'update'\)"),
    ],
)
def test_bad_hyperparameters_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        small_model(**kwargs)


def test_discrete_actions_are_refused():
    with pytest.raises(AssertionError, match="Box"):
        MOMPO("MlpPolicy", "CartPole-v1")


class NaNRewardAfter(gym.Wrapper):
    def __init__(self, after):
        super().__init__(gym.make("Pendulum-v1"))
        self.after, self.count = after, 0

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.count += 1
        return obs, (float("nan") if self.count > self.after else reward), terminated, truncated, info


def test_non_finite_loss_stops_before_parameters_change():
    model = small_model(NaNRewardAfter(after=80), seed=0)
    snapshots = []
    original_step = model._gradient_step

    def recording_step(data):
        snapshots.append(params_of(model))  # the parameters the update starts from
        return original_step(data)

    model._gradient_step = recording_step
    with pytest.raises(NonFiniteError, match="non-finite critic_loss=nan") as err:
        model.learn(300)
    assert "before any parameter was changed" in str(err.value)
    assert len(snapshots) >= 2  # some finite updates ran first
    assert same_params(snapshots[-1], params_of(model))  # the failing update changed nothing
    assert not same_params(snapshots[0], params_of(model))  # (the earlier ones did)


class ConstantPerState(ValueObjective):
    def q_values(self, observations, actions):
        return actions.new_zeros(actions.shape[:2])


def test_custom_value_objective_is_logged_by_name():
    model = small_model(seed=0, value_objectives=[ConstantPerState("flat", 0.05)])
    model.learn(100)
    assert "train/flat/kl_q_rel" in model.logger.name_to_value


# ------------------------------------------------------------------ learning
@pytest.mark.slow
@pytest.mark.usefixtures("one_torch_thread")  # the threshold was checked at 1 thread
def test_learns_pendulum():
    """CI-sized learning check: Pendulum-v1 mean return >= -300 after 6k steps. Eight sampled actions per state
    instead of the paper's 20 (the update's time goes to the target critic over them): half the time, and
    -167.1 / -146.4 / -122.7 at seeds 0 / 1 / 2 (1 thread, 2026-12-22, unseeded evaluation); seed 0 on the seeded
    evaluation (``mompo_teachers.train.evaluate``, seed 0, 10 episodes): -111.5 (2026-12-24)."""
    model = MOMPO(
        "MlpPolicy", "Pendulum-v1", seed=0, learning_starts=1000, train_freq=1, gradient_steps=1, n_steps=1,
        learning_rate=3e-4, n_action_samples=8,
        policy_kwargs=dict(net_arch=dict(pi=[64, 64], qf=[128, 128]), v_min=-1500.0, v_max=0.0),
    )  # fmt: skip
    model.learn(6000)
    mean_return = evaluate(model, "Pendulum-v1", episodes=10, seed=0)["return_mean"]
    print(f"Pendulum-v1 after 6000 steps: {mean_return:.1f}")
    assert mean_return >= -300, mean_return


def test_multi_reward_buffer_task_column_equals_sb3_n_step_buffer():
    """Column 0 of MultiRewardReplayBuffer's n-step returns is SB3's NStepReplayBuffer's, transition for transition."""
    from stable_baselines3.common.buffers import NStepReplayBuffer

    from mompo_sb3.buffers import MultiRewardReplayBuffer

    obs_space, act_space = spaces.Box(-1, 1, (3,), np.float32), spaces.Box(-1, 1, (1,), np.float32)
    ours = MultiRewardReplayBuffer(200, obs_space, act_space, n_envs=2, n_vector_rewards=2, n_steps=4, gamma=0.9)
    theirs = NStepReplayBuffer(200, obs_space, act_space, n_envs=2, n_steps=4, gamma=0.9)
    rng = np.random.default_rng(0)
    for _ in range(50):  # episodes of random length, some ended by timeouts
        obs, next_obs = rng.normal(size=(2, 3)).astype(np.float32), rng.normal(size=(2, 3)).astype(np.float32)
        action, reward = rng.uniform(-1, 1, (2, 1)).astype(np.float32), rng.normal(size=2).astype(np.float32)
        done = rng.random(2) < 0.15
        infos = [{"vector_reward": rng.normal(size=2), "TimeLimit.truncated": bool(d and rng.random() < 0.5)} for d in done]
        ours.add(obs, next_obs, action, reward, done, infos)
        theirs.add(obs, next_obs, action, reward, done, infos)
    batch_inds = np.arange(50)  # every stored transition, the last ones included
    np.random.seed(3)
    a = ours._get_samples(batch_inds)
    np.random.seed(3)  # the same env indices
    b = theirs._get_samples(batch_inds)
    assert a.rewards.shape == (50, 3)
    th.testing.assert_close(a.rewards[:, :1], b.rewards, rtol=1e-6, atol=1e-6)
    th.testing.assert_close(a.discounts, b.discounts)
    th.testing.assert_close(a.dones, b.dones)
    th.testing.assert_close(a.next_observations, b.next_observations)
    assert not th.equal(a.rewards[:, 1], a.rewards[:, 0])  # the vector columns are their own streams


@pytest.mark.parametrize("warmup", ["uniform", "policy"])
def test_warmup_actions_uniform_or_the_policy(tmp_path, monkeypatch, warmup):
    """``warmup_actions``: the ``learning_starts`` warm-up acts with uniform random actions (SB3's) or with the
    policy's samples; either way no update happens before ``learning_starts``. Saved in the zip."""
    model = small_model(seed=0, learning_starts=10_000, warmup_actions=warmup)
    calls = []
    original = model.action_space.sample
    monkeypatch.setattr(model.action_space, "sample", lambda *a, **k: calls.append(1) or original(*a, **k))
    model.learn(100)
    assert model._n_updates == 0
    assert len(calls) == (100 if warmup == "uniform" else 0)
    model.save(tmp_path / "m")
    assert MOMPO.load(tmp_path / "m").warmup_actions == warmup


def test_warmup_actions_refuses_a_bad_value():
    with pytest.raises(ValueError, match=r"warmup_actions must be one of \('uniform', 'policy'\), got 'random'"):
        small_model(warmup_actions="random")
