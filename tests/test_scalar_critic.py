"""``MOMPOPolicy(critic_type="scalar")`` (a squared-error critic, as SAC's) and ``MOMPO(task_fit=False)``
(the task's policy step from the pathwise term alone, SAC's actor loss)."""

from __future__ import annotations

import pytest
import torch as th
from helpers import small_model

from mompo_sb3 import MOMPO
from mompo_sb3.losses import temperature_dual
from mompo_sb3.update import UpdateConfig, estep, pathwise_step, update_losses

KWARGS = dict(net_arch=dict(pi=[32, 32], qf=[32, 32]), squash_actions=True)


def sac_like(critic_type="scalar", n_critics=2, **kwargs):
    options = dict(
        seed=0, action_penalty_epsilon=None, reparam_weight=1.0, entropy_coef="auto",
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
    model = sac_like(gamma=0.5, n_steps=1, entropy_coef=None, reparam_weight=0.0, learning_rate=3e-3,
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
    model = sac_like(task_fit=False)
    model.learn(120)
    model.save(tmp_path / "scalar.zip")
    loaded = MOMPO.load(tmp_path / "scalar.zip", env=model.get_env())
    assert loaded.policy.critic_type == "scalar" and loaded.policy.scalar_critic
    assert loaded.task_fit is False and loaded._update_config().task_fit is False
    obs = model.replay_buffer.sample(8).observations.numpy()
    th.testing.assert_close(th.as_tensor(loaded.predict(obs, deterministic=True)[0]),
                            th.as_tensor(model.predict(obs, deterministic=True)[0]))  # fmt: skip
    loaded.learn(20)  # trains on after loading


@pytest.mark.parametrize("value", ["gaussian", "", None, 1])
def test_bad_critic_type_is_named(value):
    with pytest.raises(ValueError, match=r"critic_type must be one of \('categorical', 'scalar'\), got " + repr(value)):
        sac_like(critic_type=value)


def estep_config(task_fit: bool) -> UpdateConfig:
    return UpdateConfig(
        epsilons=th.tensor([0.1, 0.05]), fixed_index=th.tensor([0, 1]), learned_index=th.tensor([], dtype=th.long),
        reward_columns=th.tensor([0]), n_objectives=2, n_action_samples=8, epsilon_mean=0.1, epsilon_stddev=0.01,
        bf16_critic=False, device_type="cpu", reparam_weight=1.0, task_fit=task_fit,
    )  # fmt: skip


def test_without_the_task_fit_the_weights_are_the_other_objectives_alone():
    gen = th.Generator().manual_seed(0)
    q_values, temperatures = th.randn(2, 8, 16, generator=gen), th.tensor([2.0, 0.5])
    with_fit = estep(q_values, temperatures, estep_config(True))
    without = estep(q_values, temperatures, estep_config(False))
    second = temperature_dual(q_values[1:], temperatures[1:], th.tensor([0.05])).weights.sum(dim=0)
    th.testing.assert_close(without.weights, second)
    assert not th.allclose(with_fit.weights, without.weights)
    th.testing.assert_close(without.temperature_loss, with_fit.temperature_loss)  # the task's temperature still learns


def test_without_the_task_fit_the_task_policy_loss_is_zero():
    model = sac_like(task_fit=False)
    model.learn(120)
    assert model.logger.name_to_value["train/policy_loss"] == 0.0  # the task alone: nothing to fit
    assert model.logger.name_to_value["train/reparam_loss"] != 0.0


def test_without_the_task_fit_the_pathwise_loss_is_sacs_in_reward_units():
    model = sac_like(entropy_coef=0.3, reparam_weight=2.0)
    model.learn(120)
    policy = model.policy
    obs = model.replay_buffer.sample(16).next_observations
    mean, stddev = policy.distribution(obs)
    losses = {}
    for task_fit, eta in ((True, 4.0), (False, 4.0), (False, 0.25)):
        model.task_fit, model._update = task_fit, None
        th.manual_seed(0)
        losses[task_fit, eta] = pathwise_step(policy, obs, mean, stddev, th.tensor([eta]), model._update_config())[0]
    th.testing.assert_close(losses[False, 4.0], losses[False, 0.25])  # no 1 / eta_task
    th.testing.assert_close(losses[False, 4.0], 4.0 * losses[True, 4.0])
    th.manual_seed(0)
    samples = mean + stddev * th.randn_like(mean)
    with th.no_grad():
        features = policy.extract_features(obs, policy.critic_features_extractor)
        q = policy.critic(features, policy.squash(samples))[..., 0].min(dim=1).values
    soft = q - 0.3 * policy.action_log_prob(samples, mean, stddev)
    th.testing.assert_close(losses[False, 4.0], -2.0 * soft.mean())


@pytest.mark.parametrize("value", [0, "no", None])
def test_bad_task_fit_is_named(value):
    with pytest.raises(ValueError, match=f"task_fit must be True or False, got {value!r}"):
        sac_like(task_fit=value)


def test_task_fit_off_needs_the_pathwise_step():
    with pytest.raises(ValueError, match=r"task_fit=False .* needs reparam_weight > 0 \(got reparam_weight=0.0\)"):
        small_model(seed=0, task_fit=False)
