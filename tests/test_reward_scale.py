"""``MOMPO(reward_scale=...)``: a fixed multiplier of the sampled rewards, or MR.Q's scaling by the replay
buffer's mean absolute reward (``"auto"``)."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from helpers import small_model

from mompo_sb3 import MOMPO
from mompo_sb3.mompo import REWARD_SCALE_FLOOR, REWARD_SCALE_PERIOD

KWARGS = dict(net_arch=dict(pi=[32, 32], qf=[32, 32]), squash_actions=True, critic_type="scalar")


def scalar_model(**kwargs):
    options = dict(seed=0, action_penalty_epsilon=None, reparam_weight=1.0, entropy_coef="auto", policy_kwargs=KWARGS)
    return small_model(**{**options, **kwargs})


def rewards_seen(model, monkeypatch, n_updates=3):
    """The rewards of each batch the update receives, beside the buffer's own for the same draw."""
    seen, stored = [], []
    gradient_step = model._gradient_step
    sample = model.replay_buffer.sample

    def recording_sample(*args, **kwargs):
        data = sample(*args, **kwargs)
        stored.append(data.rewards.clone())
        return data

    def recording_step(data):
        seen.append(data.rewards.clone())
        return gradient_step(data)

    monkeypatch.setattr(model.replay_buffer, "sample", recording_sample)
    monkeypatch.setattr(model, "_gradient_step", recording_step)
    model.train(gradient_steps=n_updates, batch_size=16)
    return th.stack(seen), th.stack(stored)


def test_without_a_scale_the_update_sees_the_buffers_rewards(monkeypatch):
    model = scalar_model()
    model.learn(120)
    seen, stored = rewards_seen(model, monkeypatch)
    th.testing.assert_close(seen, stored)
    assert model.reward_scales() is None


def test_a_fixed_scale_multiplies_the_sampled_rewards_and_keeps_the_buffer(monkeypatch):
    model = scalar_model(reward_scale=2.5)
    model.learn(120)
    before = model.replay_buffer.rewards.copy()
    seen, stored = rewards_seen(model, monkeypatch)
    th.testing.assert_close(seen, 2.5 * stored)
    np.testing.assert_array_equal(model.replay_buffer.rewards, before)  # the env's rewards stay as stored


def test_auto_divides_by_the_buffers_mean_absolute_reward(monkeypatch):
    model = scalar_model(reward_scale="auto")
    model.learn(120)
    buffer = model.replay_buffer
    rows = np.arange(buffer.pos).reshape(-1, *[1] * (buffer.rewards.ndim - 1))
    buffer.rewards[: buffer.pos] = np.where(rows % 2, -0.3, 0.1)  # mean |r| = 0.2
    model._reward_scale_cache = None  # re-read the buffer now
    seen, stored = rewards_seen(model, monkeypatch)
    th.testing.assert_close(seen, stored / 0.2)
    th.testing.assert_close(model.reward_scales(), th.tensor([5.0]))
    assert model.logger.name_to_value["train/reward_scale"] == pytest.approx(5.0)


def test_auto_scales_at_most_by_the_floor_and_rereads_the_buffer_every_period():
    model = scalar_model(reward_scale="auto")
    model.learn(120)
    buffer = model.replay_buffer
    buffer.rewards[: buffer.pos] = 1e-5  # a sparse task: at most 1 / floor
    model._reward_scale_cache = None
    th.testing.assert_close(model.reward_scales(), th.tensor([1.0 / REWARD_SCALE_FLOOR]))
    buffer.rewards[: buffer.pos] = 4.0
    model._n_updates = REWARD_SCALE_PERIOD + 1  # between two reads: the cached scale
    th.testing.assert_close(model.reward_scales(), th.tensor([1.0 / REWARD_SCALE_FLOOR]))
    model._n_updates = 2 * REWARD_SCALE_PERIOD
    th.testing.assert_close(model.reward_scales(), th.tensor([0.25]))


def test_auto_scale_is_recomputed_after_loading(tmp_path):
    model = scalar_model(reward_scale="auto")
    model.learn(120)
    model.save(tmp_path / "scaled.zip")
    loaded = MOMPO.load(tmp_path / "scaled.zip", env=model.get_env())
    assert loaded.reward_scale == "auto" and getattr(loaded, "_reward_scale_cache", None) is None
    loaded.learn(120)  # a fresh buffer: the scale is read from it (at the first update, then every period)
    rewards = np.abs(loaded.replay_buffer.rewards[: loaded.replay_buffer.pos].reshape(-1)).astype(np.float64)
    prefix_scales = 1.0 / np.maximum(np.cumsum(rewards) / np.arange(1, rewards.size + 1), REWARD_SCALE_FLOOR)
    cached = loaded._reward_scale_cache.item()
    assert np.min(np.abs(prefix_scales - cached) / cached) < 1e-5  # the mean of the new buffer as it then was


@pytest.mark.parametrize("value", [0, -1.0, float("nan"), float("inf"), "half", True])
def test_bad_reward_scale_is_named(value):
    with pytest.raises(ValueError, match=r"reward_scale must be None, 'auto' or a finite number > 0, got "):
        scalar_model(reward_scale=value)


def test_auto_needs_a_scalar_critic():
    with pytest.raises(ValueError, match=r"reward_scale='auto' .* needs a scalar critic .*critic_type='categorical'"):
        small_model(reward_scale="auto")


def test_teacher_trainings_critic_check_reports_q_in_reward_units():
    import gymnasium as gym

    from mompo_teachers.train import critic_check

    model = scalar_model(reward_scale=4.0)
    model.learn(120)
    env = gym.make("Pendulum-v1")
    th.manual_seed(3)
    q_units, mc_return = critic_check(model, env, seed=5)
    model.reward_scale = None  # the same critic read raw: the scaled units
    th.manual_seed(3)
    q_raw, mc_again = critic_check(model, env, seed=5)
    assert mc_again == mc_return
    assert q_units * 4.0 == pytest.approx(q_raw, rel=1e-6)
