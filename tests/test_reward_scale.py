"""``MOMPO(reward_scale=...)``: a fixed multiplier of the sampled rewards, or MR.Q's scaling by the replay
buffer's mean absolute reward (``"auto"``)."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from helpers import small_model

from mompo_sb3 import MOMPO, SACWithTeachers
from mompo_sb3.mompo import REWARD_SCALE_FLOOR, REWARD_SCALE_PERIOD

KWARGS = dict(net_arch=dict(pi=[32, 32], qf=[32, 32]), squash_actions=True, critic_type="scalar")


def scalar_model(**kwargs):
    options = dict(seed=0, action_penalty_epsilon=None, reparam_weight=1.0, policy_kwargs=KWARGS)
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


def no_op_updates(model, monkeypatch):
    """Make the update itself a no-op (its statistics kept), so that only the reward-scale refresh acts, and
    read the scale of the buffer as it is now."""
    step = model._gradient_step
    stats = step(model.replay_buffer.sample(16))
    monkeypatch.setattr(model, "_gradient_step", lambda data: stats)
    model._n_updates = 2 * REWARD_SCALE_PERIOD
    model.train(gradient_steps=1, batch_size=16)


def test_auto_scales_at_most_by_the_floor_and_rereads_the_buffer_every_period(monkeypatch):
    model = scalar_model(reward_scale="auto")
    model.learn(120)
    no_op_updates(model, monkeypatch)
    buffer = model.replay_buffer
    buffer.rewards[: buffer.pos] = 1e-5  # a sparse task: at most 1 / floor
    model._reward_scale_cache = None  # read at the next update
    model.train(gradient_steps=1, batch_size=16)
    th.testing.assert_close(model.reward_scales(), th.tensor([1.0 / REWARD_SCALE_FLOOR]))
    buffer.rewards[: buffer.pos] = 4.0
    model._n_updates = REWARD_SCALE_PERIOD + 1  # between two reads: the cached scale
    model.train(gradient_steps=1, batch_size=16)
    th.testing.assert_close(model.reward_scales(), th.tensor([1.0 / REWARD_SCALE_FLOOR]))
    model._n_updates = 2 * REWARD_SCALE_PERIOD
    model.train(gradient_steps=1, batch_size=16)
    th.testing.assert_close(model.reward_scales(), th.tensor([0.25]))


def values_in_reward_units(model, data):
    """Each critic member's task Q (online and target) in reward units, the task's and the action penalty's
    temperatures, and the entropy coefficient in reward units, on one batch."""
    policy = model.policy
    scale = model.reward_scales()[0]
    with th.no_grad():
        out = {}
        for name, critic, extractor in (("online", policy.critic, policy.critic_features_extractor),
                                        ("target", policy.critic_target, policy.critic_features_extractor_target)):  # fmt: skip
            features = policy.extract_features(data.observations, extractor)
            out[name] = policy.critic_values(critic(features, data.actions)) / scale  # [B, C * R]
        temperatures = policy.duals.temperatures()
        out["task_temperature"] = temperatures[0] / scale
        if len(temperatures) > 1:
            out["penalty_temperature"] = temperatures[1]
        if policy.log_entropy_coef is not None:
            out["entropy_coef"] = policy.log_entropy_coef.exp() / scale
    return out


@pytest.mark.parametrize("algorithm", ["MOMPO", "SACWithTeachers"])
def test_a_new_auto_scale_leaves_every_value_the_same_in_reward_units(monkeypatch, algorithm):
    if algorithm == "MOMPO":
        model = scalar_model(reward_scale="auto", action_penalty_epsilon=1e-3,
                             policy_kwargs={**KWARGS, "n_critics": 2})  # fmt: skip
    else:  # its entropy coefficient is in the critic's units too
        model = SACWithTeachers("MlpPolicy", "Pendulum-v1", seed=0, reward_scale="auto", learning_starts=64,
                                batch_size=32, buffer_size=2000, policy_kwargs={"net_arch": {"pi": [32, 32], "qf": [32, 32]}})  # fmt: skip
    model.learn(150)
    no_op_updates(model, monkeypatch)
    model.tau = 0.0  # SACWithTeachers' Polyak step would move its target otherwise; only the rescale acts
    data = model.replay_buffer.sample(32)
    before = values_in_reward_units(model, data)
    old_scale = model.reward_scales().item()
    model.replay_buffer.rewards[: model.replay_buffer.pos] *= 8.0  # the rewards' units change 8x
    model._n_updates = 3 * REWARD_SCALE_PERIOD
    model.train(gradient_steps=1, batch_size=16)
    assert model.reward_scales().item() == pytest.approx(old_scale / 8.0, rel=1e-5)
    after = values_in_reward_units(model, data)
    assert algorithm == "MOMPO" or "entropy_coef" in before
    for name, value in before.items():
        th.testing.assert_close(after[name], value, rtol=1e-5, atol=1e-6, msg=name)
    assert before["online"].abs().max() > 1e-3  # the comparison is not of zeros
    target = model._low_precision_target  # the bf16 copy of the target critic follows
    if target is not None and hasattr(target, "weights"):
        th.testing.assert_close(target.weights[-1][1], model.policy.critic_target.logits.bias.float())


def test_without_the_correction_the_critic_would_keep_the_old_scale(monkeypatch):
    """The check above can fail: the critic's raw outputs do change by the ratio."""
    model = scalar_model(reward_scale="auto")
    model.learn(150)
    no_op_updates(model, monkeypatch)
    data = model.replay_buffer.sample(32)
    policy = model.policy
    features = policy.extract_features(data.observations, policy.critic_features_extractor)
    raw = policy.critic_values(policy.critic(features, data.actions)).detach()
    model.replay_buffer.rewards[: model.replay_buffer.pos] *= 8.0
    model._n_updates = 3 * REWARD_SCALE_PERIOD
    model.train(gradient_steps=1, batch_size=16)
    th.testing.assert_close(policy.critic_values(policy.critic(features, data.actions)).detach(), raw / 8.0)


def test_rescale_values_rejects_bad_factors():
    model = scalar_model(reward_scale="auto")
    with pytest.raises(ValueError, match=r"factors must be > 0"):
        model.policy.rescale_values(th.tensor([0.0]), th.ones(1))
    with pytest.raises(ValueError, match=r"needs \[1\] head and \[1\] temperature factors, got \(2,\)"):
        model.policy.rescale_values(th.ones(2), th.ones(1))
    with pytest.raises(ValueError, match=r"only a scalar critic's values rescale exactly.*'categorical'"):
        small_model().policy.rescale_values(th.ones(1), th.ones(1))


def test_auto_scale_is_saved_and_read_again_after_loading(tmp_path):
    model = scalar_model(reward_scale="auto")
    model.learn(120)
    saved_scale = model.reward_scales().item()
    model.save(tmp_path / "scaled.zip")
    loaded = MOMPO.load(tmp_path / "scaled.zip", env=model.get_env())
    assert loaded.reward_scale == "auto" and loaded._reward_scale_cache is None
    assert loaded.reward_scales().item() == pytest.approx(saved_scale)  # the units the loaded critic is in
    policy = loaded.policy
    obs = th.as_tensor(model.replay_buffer.observations[:16, 0])
    actions = th.as_tensor(model.replay_buffer.actions[:16, 0])
    features = policy.extract_features(obs, policy.critic_features_extractor)
    q_loaded = policy.critic_values(policy.critic(features, actions)).detach() / saved_scale
    loaded.replay_buffer.add(  # a fresh buffer, read at the first update: the critic moves to its scale
        model.replay_buffer.observations[0], model.replay_buffer.next_observations[0],
        model.replay_buffer.actions[0], np.array([3.0]), np.array([False]), [{}],
    )  # fmt: skip
    loaded._refresh_reward_scales()
    new_scale = loaded.reward_scales().item()
    assert new_scale == pytest.approx(1 / 3.0)
    q_rescaled = policy.critic_values(policy.critic(features, actions)).detach() / new_scale
    th.testing.assert_close(q_rescaled, q_loaded, rtol=1e-5, atol=1e-6)
    loaded.learn(120)  # and learning goes on from it, at that scale until the next period
    assert loaded.reward_scales().item() == pytest.approx(new_scale)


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
