"""``MOMPO(entropy_coef=...)``: SAC's entropy bonus in the pathwise step, alpha fixed or learned."""

from __future__ import annotations

import math

import pytest
import torch as th
from helpers import small_model

from mompo_sb3 import MOMPO
from mompo_sb3.update import pathwise_step
from mompo_teachers.train import evaluate

SQUASH = dict(net_arch=dict(pi=[32, 32], qf=[32, 32]), squash_actions=True)


def entropy_model(**kwargs):
    options = dict(seed=0, policy_kwargs=SQUASH, action_penalty_epsilon=None, reparam_weight=1.0, entropy_coef="auto")
    return small_model(**{**options, **kwargs})


def test_off_by_default():
    model = small_model(seed=0)
    assert model.policy.log_entropy_coef is None and len(model.policy.dual_optimizer.param_groups) == 1
    assert not model._update_config().entropy_bonus


@pytest.mark.parametrize("squash", [True, False])
def test_action_log_prob_is_the_density_of_the_action(squash):
    model = entropy_model(policy_kwargs={**SQUASH, "squash_actions": squash})
    gen = th.Generator().manual_seed(0)
    mean, stddev = th.randn(64, 1, generator=gen) * 2, th.rand(64, 1, generator=gen) + 0.1
    samples = mean + stddev * th.randn(64, 1, generator=gen)
    base = th.distributions.Normal(mean, stddev)
    if squash:
        reference = th.distributions.TransformedDistribution(base, [th.distributions.TanhTransform()])
        expected = reference.log_prob(th.tanh(samples)).sum(-1)
        # the tanh's flat ends lose float32 precision in the reference (it inverts tanh); compare inside them
        inside = th.tanh(samples).abs().squeeze(-1) < 0.999
    else:
        expected, inside = base.log_prob(samples).sum(-1), th.ones(64, dtype=th.bool)
    got = model.policy.action_log_prob(samples, mean, stddev)
    th.testing.assert_close(got[inside], expected[inside], rtol=1e-4, atol=1e-4)
    assert th.isfinite(model.policy.action_log_prob(th.full((4, 1), 40.0), th.zeros(4, 1), th.ones(4, 1))).all()


def test_the_bonus_pulls_saturated_means_in_and_widens_the_stddev():
    model = entropy_model(entropy_coef=1e3)  # the bonus dominates the task's Q
    model.learn(60)  # buffer and networks in place
    policy, config = model.policy, model._update_config()
    obs = model.replay_buffer.sample(16).next_observations
    mean = th.full((16, 1), 3.0, requires_grad=True)  # tanh(3) ~ 0.995: near the bound
    stddev = th.full((16, 1), 0.3, requires_grad=True)
    th.manual_seed(0)
    loss, log_prob = pathwise_step(policy, obs, mean, stddev, th.ones(1), config)
    assert log_prob is not None and log_prob.shape == (16,)
    grad_mean, grad_stddev = th.autograd.grad(loss, (mean, stddev))
    assert (grad_mean > 0).all()  # descending the loss moves the mean back towards 0
    assert (grad_stddev < 0).all()  # and widens the Gaussian


def test_fixed_coefficient_stays_and_is_logged():
    model = entropy_model(entropy_coef=0.2)
    assert not model.policy.log_entropy_coef.requires_grad
    assert len(model.policy.dual_optimizer.param_groups) == 1
    model.learn(120)
    assert model.policy.log_entropy_coef.exp().item() == pytest.approx(0.2)
    assert model.logger.name_to_value["train/entropy_coef"] == pytest.approx(0.2)
    assert math.isfinite(model.logger.name_to_value["train/entropy"])
    assert "train/entropy_coef_loss" not in model.logger.name_to_value  # only where alpha is learned


@pytest.mark.parametrize(("target", "direction"), [(50.0, 1), (-50.0, -1)])
def test_learned_coefficient_moves_towards_the_target_entropy(target, direction):
    model = entropy_model(entropy_coef="auto_0.5", target_entropy=target, learning_rate=1e-2)
    assert model._entropy_setting() == (0.5, True, target)
    model.learn(150)  # 100 updates: the entropy of a 1-D tanh Gaussian is below 50 and above -50
    change = model.policy.log_entropy_coef.item() - math.log(0.5)
    assert direction * change > 0.5  # SAC's rule: alpha rises while the entropy is below the target, falls above it
    assert math.isfinite(model.logger.name_to_value["train/entropy_coef_loss"])


def test_auto_target_is_minus_the_action_dimension():
    model = entropy_model(env="MountainCarContinuous-v0")
    assert model._entropy_setting() == (1.0, True, -1.0)


def test_save_load_round_trip(tmp_path):
    model = entropy_model(entropy_coef="auto_0.3")
    model.learn(120)
    model.save(tmp_path / "m")
    loaded = MOMPO.load(tmp_path / "m", device="cpu")
    assert loaded.policy.learn_entropy_coef
    assert loaded.policy.log_entropy_coef.item() == model.policy.log_entropy_coef.item()
    state, loaded_state = model.policy.dual_optimizer.state_dict(), loaded.policy.dual_optimizer.state_dict()
    assert len(loaded_state["param_groups"]) == 2
    th.testing.assert_close(loaded_state["state"][len(state["state"]) - 1]["exp_avg"],
                            state["state"][len(state["state"]) - 1]["exp_avg"])  # fmt: skip


@pytest.mark.parametrize("value", ["autox", "auto_-1", "auto_x", -1.0, float("nan"), True, [1.0]])
def test_bad_coefficients_are_named(value):
    with pytest.raises(ValueError, match=r"entropy_coef must be None, a finite number >= 0, 'auto'"):
        entropy_model(entropy_coef=value)


def test_needs_the_pathwise_step_and_a_valid_target():
    with pytest.raises(ValueError, match=r"entropy_coef='auto' acts through the pathwise step: it needs reparam_weight > 0"):
        entropy_model(reparam_weight=0.0)
    with pytest.raises(ValueError, match=r"target_entropy must be 'auto' \(-dim\(A\) = -1\) or a finite number, got 'x'"):
        entropy_model(target_entropy="x")


def soft_and_hard_targets(model, data):
    """The projected target of one batch with and without ``soft_target`` (same noise, fp32 critic)."""
    out = {}
    for soft in (False, True):
        model.soft_target = soft
        model._update = None
        th.manual_seed(0)
        out[soft] = model._target_pass(data)
    return out[False], out[True]


def test_soft_target_shifts_the_task_bootstrap_by_the_discounted_entropy():
    # a support wide enough that neither target is clipped at its ends: the shift is then exact in the mean
    model = entropy_model(entropy_coef=0.5, v_min=-200.0, v_max=200.0, n_atoms=401, gamma=0.9)
    model.learn(80)
    data = model.replay_buffer.sample(32)
    hard, soft = soft_and_hard_targets(model, data)
    policy, atoms = model.policy, model.policy.atoms
    th.testing.assert_close(soft.q_values, hard.q_values)  # the E-step's Q is the critic's, unchanged
    entropy = -policy.action_log_prob(hard.sampled, hard.mean_old, hard.stddev_old).mean(dim=0)  # [B]
    gamma_n = data.discounts if data.discounts is not None else 0.9  # the n-step buffer's gamma^n
    discounts = (gamma_n * (1.0 - data.dones)).squeeze(-1)
    shift = (soft.target_probs[:, 0] @ atoms) - (hard.target_probs[:, 0] @ atoms)
    th.testing.assert_close(shift, discounts * 0.5 * entropy, rtol=1e-3, atol=1e-3)
    assert shift.abs().max() > 0.1  # a shift this test can see
    assert th.equal(soft.target_probs[:, 1:], hard.target_probs[:, 1:])  # other objectives keep their targets


def test_soft_target_with_zero_alpha_is_the_plain_target():
    model = entropy_model(entropy_coef=0.0)
    model.learn(80)
    hard, soft = soft_and_hard_targets(model, model.replay_buffer.sample(16))
    th.testing.assert_close(soft.target_probs, hard.target_probs)


def test_soft_target_learns_and_survives_save_load(tmp_path):
    model = entropy_model(soft_target=True)
    model.learn(120)
    assert model._update_config().soft_target
    model.save(tmp_path / "soft.zip")
    loaded = MOMPO.load(tmp_path / "soft.zip")
    assert loaded.soft_target and loaded._update_config().soft_target


@pytest.mark.parametrize("value", [1, "yes", None])
def test_bad_soft_target_is_named(value):
    with pytest.raises(ValueError, match=f"soft_target must be True or False, got {value!r}"):
        entropy_model(soft_target=value)


def test_soft_target_needs_the_bonus():
    with pytest.raises(ValueError, match="soft_target=True .* needs entropy_coef set"):
        small_model(seed=0, reparam_weight=1.0, soft_target=True)


@pytest.mark.slow
@pytest.mark.usefixtures("one_torch_thread")  # the threshold was checked at 1 thread
def test_tanh_policy_with_the_learned_bonus_learns_pendulum():
    """CI-sized learning check of the humanoid run-15 recipe's policy side (tanh, pathwise step beta 1,
    learned entropy bonus) on Pendulum-v1: >= -300 after 6k steps, with 8 sampled actions per state for CI time
    (-171.0 / -147.1 at seeds 0 / 1, 1 thread, 2026-12-22, unseeded evaluation; -221 at seed 0 with the default 20;
    seed 0 on the seeded evaluation, ``mompo_teachers.train.evaluate`` at seed 0: -124.5, 2026-12-24)."""
    model = MOMPO(
        "MlpPolicy", "Pendulum-v1", seed=0, learning_starts=1000, train_freq=1, gradient_steps=1, n_steps=1,
        v_min=-1500.0, v_max=0.0, learning_rate=3e-4, reparam_weight=1.0, action_penalty_epsilon=None,
        entropy_coef="auto", n_action_samples=8, policy_kwargs=dict(squash_actions=True, net_arch=dict(pi=[64, 64], qf=[128, 128])),
    )  # fmt: skip
    model.learn(6000)
    mean_return = evaluate(model, "Pendulum-v1", episodes=10, seed=0)["return_mean"]
    assert mean_return >= -300, mean_return
    assert model.logger.name_to_value["train/entropy_coef"] < 1.0  # alpha came down from its initial 1
