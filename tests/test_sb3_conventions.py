"""SB3's conventions for off-policy algorithms, as SB3 tests SAC and TD3 with them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from helpers import SMALL
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, NatureCNN

from mompo_sb3 import MOMPO, MOMPOPolicy


def test_policy_saved_alone_loads_back_with_equal_predictions(tmp_path):
    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, **{**SMALL, "policy_kwargs": dict(
        net_arch=dict(pi=[16], qf=[16]), optimizer_kwargs=dict(weight_decay=1e-3))})  # fmt: skip
    model.learn(80)
    model.policy.save(tmp_path / "policy.pth")
    policy = MOMPOPolicy.load(tmp_path / "policy.pth")
    obs = np.random.default_rng(0).uniform(-1, 1, (6, 3)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], policy.predict(obs, deterministic=True)[0])
    assert policy.actor.optimizer.param_groups[0]["weight_decay"] == 1e-3  # optimizer kwargs kept
    assert isinstance(policy.actor.optimizer, th.optim.Adam)


class BatchNormExtractor(BaseFeaturesExtractor):
    def __init__(self, observation_space: spaces.Box) -> None:
        super().__init__(observation_space, features_dim=8)
        self.net = th.nn.Sequential(th.nn.Linear(observation_space.shape[0], 8), th.nn.BatchNorm1d(8))

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.net(observations)


def test_batch_norm_statistics_reach_the_targets():
    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, **{**SMALL, "target_update_period": 1000, "policy_kwargs": dict(
        net_arch=dict(pi=[16], qf=[16]), features_extractor_class=BatchNormExtractor)})  # fmt: skip
    model.learn(100)  # 50 updates, no target update yet
    online = model.policy.critic_features_extractor.net[1]
    target = model.policy.critic_features_extractor_target.net[1]
    assert not th.equal(online.running_mean, target.running_mean)  # the online statistics moved
    model._update_targets()
    for a, b in ((online, target), (model.policy.actor_features_extractor.net[1],
                                    model.policy.actor_features_extractor_target.net[1])):  # fmt: skip
        assert th.equal(a.running_mean, b.running_mean) and th.equal(a.running_var, b.running_var)
    # Polyak targets average the weights but copy the statistics (as SAC).
    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, tau=0.1, **{**SMALL, "target_update_period": 1000, "policy_kwargs":
                  dict(net_arch=dict(pi=[16], qf=[16]), features_extractor_class=BatchNormExtractor)})  # fmt: skip
    model.learn(100)
    model._update_targets()
    online = model.policy.critic_features_extractor.net[1]
    target = model.policy.critic_features_extractor_target.net[1]
    assert th.equal(online.running_mean, target.running_mean)
    assert not th.equal(model.policy.critic.logits.weight, model.policy.critic_target.logits.weight)


class MatrixActionEnv(gym.Env):
    """Actions of shape (2, 2); the reward prefers a = [[0.5, -0.5], [0.2, 0.0]]."""

    observation_space = spaces.Box(-1, 1, (3,), np.float32)
    action_space = spaces.Box(-1, 1, (2, 2), np.float32)
    best = np.array([[0.5, -0.5], [0.2, 0.0]], np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.observation_space.sample(), {}

    def step(self, action):
        assert action.shape == (2, 2), action.shape
        self.t += 1
        return self.observation_space.sample(), -float(np.abs(action - self.best).sum()), False, self.t >= 50, {}


def test_multidimensional_box_actions_through_predict_and_learn():
    config = {**SMALL, "policy_kwargs": {**SMALL["policy_kwargs"], "v_min": -400.0, "v_max": 0.0}}
    model = MOMPO("MlpPolicy", MatrixActionEnv(), seed=0, **config)
    obs = np.zeros(3, np.float32)
    assert model.predict(obs)[0].shape == (2, 2)
    for n in (1, 2, 3):
        assert model.predict(np.zeros((n, 3), np.float32))[0].shape == (n, 2, 2)
    model.learn(400)
    assert model._n_updates > 300


def test_cnn_policy_alias_uses_nature_cnn():
    class ImageEnv(gym.Env):
        observation_space = spaces.Box(0, 255, (36, 36, 3), np.uint8)
        action_space = spaces.Box(-1, 1, (2,), np.float32)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return self.observation_space.sample(), {}

        def step(self, action):
            return self.observation_space.sample(), 0.0, False, False, {}

    model = MOMPO("CnnPolicy", ImageEnv(), n_steps=1, buffer_size=500, learning_starts=20, batch_size=8,
                  n_action_samples=4, policy_kwargs=dict(net_arch=dict(pi=[16], qf=[16])))  # fmt: skip
    assert isinstance(model.policy.actor_features_extractor, NatureCNN)
    model.learn(30)
    assert model._n_updates > 0


def test_empty_net_arch_is_refused_with_the_reason():
    with pytest.raises(ValueError, match=r"net_arch=\[\] is refused"):
        MOMPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[]))


def test_save_to_and_load_from_a_file_object():
    import io

    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(60)
    buffer = io.BytesIO()
    model.save(buffer)
    buffer.seek(0)
    loaded = MOMPO.load(buffer, env=gym.make("Pendulum-v1"))
    obs = np.zeros(3, np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])


def test_load_without_env_then_set_env_and_replay_buffer_round_trip(tmp_path):
    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(120)
    model.save(tmp_path / "m")
    model.save_replay_buffer(tmp_path / "buffer")
    loaded = MOMPO.load(tmp_path / "m")
    assert loaded.get_env() is None
    loaded.set_env(gym.make("Pendulum-v1"))
    loaded.load_replay_buffer(tmp_path / "buffer")
    assert loaded.replay_buffer.size() == model.replay_buffer.size() == 120
    np.testing.assert_array_equal(loaded.replay_buffer.observations[:120], model.replay_buffer.observations[:120])
    loaded.learn(20, reset_num_timesteps=False)
    assert loaded.num_timesteps == 140


def test_a_callback_returning_false_stops_training():
    from stable_baselines3.common.callbacks import BaseCallback

    class StopAt(BaseCallback):
        def _on_step(self) -> bool:
            return self.num_timesteps < 75

    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(500, callback=StopAt())
    assert model.num_timesteps == 75


def test_vec_normalize_and_hindsight_replay():
    from stable_baselines3 import HerReplayBuffer
    from stable_baselines3.common.envs import BitFlippingEnv
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    env = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]), norm_reward=False)
    model = MOMPO("MlpPolicy", env, seed=0, **SMALL)
    model.learn(100)
    assert model._vec_normalize_env is env and model._n_updates > 0
    her_env = BitFlippingEnv(n_bits=4, continuous=True, max_steps=4)
    model = MOMPO("MultiInputPolicy", her_env, n_steps=1, replay_buffer_class=HerReplayBuffer,
                  replay_buffer_kwargs=dict(n_sampled_goal=2, goal_selection_strategy="future"), seed=0,
                  **{**SMALL, "learning_starts": 20})  # fmt: skip
    model.learn(80)
    assert model._n_updates > 0 and isinstance(model.replay_buffer, HerReplayBuffer)


@pytest.mark.parametrize("tau", [0.005, 0.3, 1.0])
def test_target_update_equals_sb3_polyak_update(tau):
    """The foreach target update is SB3's ``polyak_update`` (``tau=1``: a copy) on every online/target pair."""
    from stable_baselines3.common.utils import polyak_update

    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, tau=tau, **{**SMALL, "target_update_period": 1000})
    model.learn(100)  # the online networks moved, the targets not yet
    pairs = model.policy.online_target_pairs()
    expected = [[p.detach().clone() for p in target.parameters()] for _, target in pairs]
    with th.no_grad():
        for (online, _), copies in zip(pairs, expected, strict=True):
            polyak_update(list(online.parameters()), copies, tau)
    assert any(not th.equal(a, b) for (_, t), c in zip(pairs, expected, strict=True)
               for a, b in zip(t.parameters(), c, strict=True))  # fmt: skip
    model._update_targets()
    for (_, target), copies in zip(pairs, expected, strict=True):
        for actual, reference in zip(target.parameters(), copies, strict=True):
            th.testing.assert_close(actual, reference, rtol=0, atol=1e-6)


def test_mompo_signature_holds_sb3s_mo_mpos_and_the_speed_options_only():
    import inspect

    from mompo_sb3 import SACWithTeachers

    params = set(inspect.signature(MOMPO.__init__).parameters) - {"self"}
    assert len(params) <= 43, sorted(params)
    # the critic's shape is the policy's (policy_kwargs), the CPU settings the process's (mompo_sb3.runtime);
    # one keyword each for what runs in bf16, what is compiled, and the extra reward streams
    moved = {"v_min", "v_max", "n_atoms", "teacher_epsilon_max", "flush_denormal", "tune_allocator", "compile_target",
             "compile_update", "vector_reward_epsilons", "vector_reward_names", "bf16_target", "bf16_critic"}  # fmt: skip
    assert not params & moved
    assert not set(inspect.signature(SACWithTeachers.__init__).parameters) & (moved - {"bf16_critic"})


def test_a_model_saved_with_the_former_compile_flags_loads_with_their_compile_mode():
    """The shipped line teacher was saved with ``compile_target=False, compile_update=False``: it loads as
    ``compile="none"``, without the old attributes."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "teachers" / "zoo" / "point_mass-line-x.zip"
    model = MOMPO.load(path)
    assert model.compile == "none"
    assert "compile_update" not in model.__dict__ and "compile_target" not in model.__dict__
