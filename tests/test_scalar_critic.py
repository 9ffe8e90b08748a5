"""``MOMPOPolicy(critic_type="scalar")``: a squared-error critic, as SAC's, under MOMPO's update."""

from __future__ import annotations

import pytest
import torch as th
from helpers import small_model

from mompo_sb3 import MOMPO
from mompo_sb3.update import pathwise_step, update_losses

KWARGS = dict(net_arch=dict(pi=[32, 32], qf=[32, 32]), squash_actions=True)


def sac_like(critic_type="scalar", n_critics=2, **kwargs):
    options = dict(
        seed=0, action_penalty_epsilon=None, reparam_weight=1.0,
        policy_kwargs={**KWARGS, "critic_type": critic_type, "n_critics": n_critics},
    )  # fmt: skip
    return small_model(**{**options, **kwargs})


def test_scalar_critic_has_one_output_per_head():
    model = sac_like()
    critic = model.policy.critic
    assert critic.n_atoms == 1 and all(member.logits.out_features == 1 for member in critic.members)
    obs = th.zeros(5, 3)
    out = critic(obs, th.zeros(5, 1))
    assert out.shape == (5, 2, 1)  # 2 members x 1 head, 1 output
    th.testing.assert_close(model.policy.critic_values(out), out[..., 0])


@pytest.mark.parametrize("n_critics", [1, 2])
def test_scalar_target_is_the_reward_plus_the_discounted_mean_of_the_lowest_q(n_critics):
    model = sac_like(n_critics=n_critics, gamma=0.9)
    model.learn(120)
    data = model.replay_buffer.sample(16)
    th.manual_seed(0)
    target = model._target_pass(data)
    policy = model.policy
    with th.no_grad():
        features = policy.extract_features(data.next_observations, policy.critic_features_extractor_target)
        out = policy.critic_target.forward_samples(features, target.actions)[..., 0]  # [N, B, C]
        q = out.min(dim=-1).values  # [N, B]
    gamma_n = data.discounts if data.discounts is not None else 0.9
    discounts = (gamma_n * (1.0 - data.dones)).squeeze(-1)
    expected = data.rewards[:, 0] + discounts * q.mean(dim=0)
    assert target.target_probs.shape == (16, 1, 1)
    th.testing.assert_close(target.target_probs[:, 0, 0], expected)
    th.testing.assert_close(target.q_values[0], q)  # the E-step sees the same lowest-member Q


def test_scalar_critic_loss_is_half_the_squared_error_summed_over_members():
    model = sac_like()
    model.learn(120)
    data = model.replay_buffer.sample(16)
    target = model._target_pass(data)
    policy, config = model.policy, model._update_config()
    losses, _ = update_losses(policy, data.observations, data.actions, data.next_observations, target, config)
    with th.no_grad():
        features = policy.extract_features(data.observations, policy.critic_features_extractor)
        q = policy.critic(features, data.actions)[..., 0]  # [B, 2]
    expected = sum(0.5 * (q[:, c] - target.target_probs[:, 0, 0]).square().mean() for c in range(2))
    th.testing.assert_close(losses.critic_loss, expected)


def test_scalar_critic_learns_the_value_of_a_constant_reward():
    """On Pendulum with rewards replaced by 1 per step and no terminations the soft-free target is 1 / (1 - gamma)."""
    model = sac_like(gamma=0.5, n_steps=1, reparam_weight=0.0, learning_rate=3e-3,
                     policy_kwargs={**KWARGS, "critic_type": "scalar"})  # fmt: skip
    model.learn(60)
    model.replay_buffer.rewards[:] = 1.0
    model.replay_buffer.dones[:] = 0.0
    model.train(gradient_steps=400, batch_size=32)
    data = model.replay_buffer.sample(64)
    with th.no_grad():
        features = model.policy.extract_features(data.observations, model.policy.critic_features_extractor)
        q = model.policy.critic(features, data.actions)[..., 0]
    assert abs(q.mean().item() - 2.0) < 0.2, q.mean().item()  # 1 / (1 - 0.5)


def test_scalar_critic_survives_save_load(tmp_path):
    model = sac_like()
    model.learn(120)
    model.save(tmp_path / "scalar.zip")
    loaded = MOMPO.load(tmp_path / "scalar.zip", env=model.get_env())
    assert loaded.policy.critic_type == "scalar" and loaded.policy.scalar_critic
    obs = model.replay_buffer.sample(8).observations.numpy()
    th.testing.assert_close(th.as_tensor(loaded.predict(obs, deterministic=True)[0]),
                            th.as_tensor(model.predict(obs, deterministic=True)[0]))  # fmt: skip
    loaded.learn(20)  # trains on after loading


@pytest.mark.parametrize("value", ["gaussian", "", None, 1])
def test_bad_critic_type_is_named(value):
    with pytest.raises(ValueError, match=r"critic_type must be one of \('categorical', 'scalar'\), got " + repr(value)):
        sac_like(critic_type=value)


def test_the_pathwise_term_is_the_lowest_task_q_over_the_task_temperature():
    """``reparam_weight`` beta: ``-beta * mean_B min_i Q_i(s', mu + sigma eps) / eta_task``, inside MO-MPO's step (its
    size set by the task's temperature)."""
    model = sac_like(reparam_weight=2.0)
    model.learn(120)
    policy = model.policy
    obs = model.replay_buffer.sample(16).next_observations
    mean, stddev = policy.distribution(obs)
    losses = {}
    for eta in (4.0, 0.25):
        th.manual_seed(0)
        losses[eta] = pathwise_step(policy, obs, mean, stddev, th.tensor([eta]), model._update_config())
    th.testing.assert_close(losses[0.25], 16.0 * losses[4.0])
    th.manual_seed(0)
    samples = mean + stddev * th.randn_like(mean)
    with th.no_grad():
        features = policy.extract_features(obs, policy.critic_features_extractor)
        q = policy.critic(features, policy.squash(samples))[..., 0].min(dim=1).values
    th.testing.assert_close(losses[4.0], -2.0 * q.mean() / 4.0)
