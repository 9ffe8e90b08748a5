"""The pathwise task term (``reparam_weight``): its gradient reaches the policy only, and it
estimates the same gradient as MO-MPO's own task step, at the same scale."""

from __future__ import annotations

import pytest
import torch as th
from helpers import pathwise_loss, small_model

import mompo_envs  # noqa: F401  (registers the ids)
from mompo_sb3 import MOMPO
from mompo_sb3.losses import mstep_loss


def _model_with_data(**kwargs):
    model = small_model(seed=0, reparam_weight=1.0, **kwargs)
    model.learn(120)  # a trained (non-constant) critic and filled replay
    data = model.replay_buffer.sample(8)
    return model, model._update_config(), data.next_observations


def _q_task(model, observations, actions):  # [B], [B, D] or [N, B, D] -> Q of the online task head
    policy = model.policy
    features = policy.extract_features(observations, policy.critic_features_extractor)
    logits = policy.critic(features.expand(*actions.shape[:-1], features.shape[-1]), actions)
    return th.softmax(logits[..., 0, :].float(), dim=-1) @ policy.atoms


def test_reparam_gradient_reaches_the_policy_and_not_the_critic():
    model, config, obs = _model_with_data()
    policy = model.policy
    features = policy.extract_features(obs, policy.actor_features_extractor)
    mean, stddev = policy.actor(features)
    policy.zero_grad(set_to_none=True)
    pathwise_loss(policy, obs, mean, stddev, th.tensor(0.5), config).backward()
    actor_grads = [p.grad for p in policy.actor.parameters()]
    assert any(g is not None and g.abs().sum() > 0 for g in actor_grads)
    assert all(p.grad is None for p in policy.critic.parameters())


def test_reparam_gradient_is_the_critics_action_gradient_over_the_temperature():
    model, config, obs = _model_with_data()
    policy = model.policy
    with th.no_grad():
        mean0, _ = policy.actor(policy.extract_features(obs, policy.actor_features_extractor))
    mean0 = mean0.clamp(-0.8, 0.8)  # inside the bounds, where the critic sees the action
    mean = mean0.clone().requires_grad_(True)
    eta = th.tensor(0.3)
    (grad,) = th.autograd.grad(pathwise_loss(policy, obs, mean, th.full_like(mean, 1e-6), eta, config), mean)
    point = mean0.clone().requires_grad_(True)
    (dq,) = th.autograd.grad(_q_task(model, obs, point).sum(), point)
    th.testing.assert_close(grad, -dq / eta / len(obs), rtol=1e-3, atol=1e-6)


def test_reparam_step_matches_the_sampled_mpo_step_for_a_small_kl():
    """The M-step's weighted likelihood of q ∝ pi_old exp(Q/eta), many samples, a small KL: its
    gradient on the mean is the pathwise one (Stein's identity), which is what the term adds."""
    model, config, obs = _model_with_data()
    policy = model.policy
    th.manual_seed(1)
    batch, dim = len(obs), model.action_space.shape[0]
    mean_old = th.empty(batch, dim).uniform_(-0.5, 0.5)
    stddev_old = th.full((batch, dim), 0.02)
    samples = mean_old + stddev_old * th.randn(20000, batch, dim)  # [N, B, D]
    with th.no_grad():
        q = _q_task(model, obs, samples)  # [N, B]
        eta = 20.0 * q.std(dim=0).mean()  # KL(q || pi_old) ~ 1e-3: the small-step regime
        weights = th.softmax(q / eta, dim=0)
    mean = mean_old.clone().requires_grad_(True)
    zero = th.zeros(1)
    mpo = mstep_loss(samples, weights, mean, stddev_old, mean_old, stddev_old, zero, zero, 5e-3, 5e-6).policy_loss
    (mpo_grad,) = th.autograd.grad(mpo, mean)
    mean = mean_old.clone().requires_grad_(True)
    (path_grad,) = th.autograd.grad(pathwise_loss(policy, obs, mean, stddev_old, eta, config), mean)
    cosine = th.nn.functional.cosine_similarity(mpo_grad.flatten(), path_grad.flatten(), dim=0)
    assert cosine > 0.9, cosine
    ratio = path_grad.norm() / mpo_grad.norm()
    assert 0.7 < ratio < 1.4, ratio


def test_reparam_weight_off_by_default_and_logged_when_on():
    model = small_model(seed=0)
    assert model.reparam_weight == 0.0
    model.learn(60)
    assert model.logger.name_to_value["train/reparam_loss"] == 0.0
    model = small_model(seed=0, reparam_weight=0.5)
    model.learn(60)
    assert model.logger.name_to_value["train/reparam_loss"] != 0.0


@pytest.mark.parametrize("value", [-0.1, float("nan"), float("inf")])
def test_bad_reparam_weight_is_named(value):
    with pytest.raises(ValueError, match="reparam_weight"):
        MOMPO("MlpPolicy", "Pendulum-v1", reparam_weight=value)


def test_reparam_weight_needs_the_task_objective():
    with pytest.raises(ValueError, match="needs the task objective"):
        MOMPO("MlpPolicy", "mompo/point_mass-origin-v0", epsilon=None, vector_rewards=[0.1], reparam_weight=1.0)


def test_reparam_weight_survives_save_and_load(tmp_path):
    model = small_model(seed=0, reparam_weight=0.7)
    model.save(tmp_path / "m.zip")
    assert MOMPO.load(tmp_path / "m.zip").reparam_weight == 0.7


def test_compiled_update_with_the_pathwise_term_stays_compiled_and_matches_eager_elsewhere():
    import warnings

    model = small_model(seed=0, reparam_weight=1.0, compile="update", bf16=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # a fallback to eager would warn
        model.learn(80)
    functions = model._update_functions()
    assert functions.losses.active
    data = model.replay_buffer.sample(32)
    target = model._target_pass(data)
    args = (data.observations, data.actions, data.next_observations, target)
    fast, _ = functions.losses.compiled(*args)
    slow, _ = functions.eager_losses(*args)
    # The term draws its own noise (compiled and eager draw differently): the other losses agree,
    # and the term has the same sign and order of magnitude.
    for name in ("critic_loss", "policy_loss", "kl_penalty", "temperature_loss"):
        assert th.allclose(getattr(fast, name), getattr(slow, name), rtol=2e-2, atol=1e-6), name
    assert th.isfinite(fast.reparam_loss) and fast.reparam_loss * slow.reparam_loss > 0
    with th._dynamo.config.patch(error_on_recompile=True):
        model.learn(30, reset_num_timesteps=False)
    assert functions.losses.active
