"""``policy_kwargs.squash_actions``: actions are tanh of the Gaussian's samples (as SAC's)."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from helpers import pathwise_loss, small_model, squashed_log_prob

from mompo_sb3 import MOMPO, Teacher

SQUASH = dict(net_arch=dict(pi=[32, 32], qf=[32, 32]), squash_actions=True)


@pytest.fixture(scope="module")
def squashed():
    model = small_model(seed=0, policy_kwargs=SQUASH, action_penalty_epsilon=None, reparam_weight=1.0)
    model.learn(120)
    return model


def test_off_by_default_and_bad_values_named():
    assert small_model(seed=0).policy.squash_actions is False
    with pytest.raises(ValueError, match="squash_actions must be True or False, got 'yes'"):
        small_model(seed=0, policy_kwargs=dict(squash_actions="yes"))


def test_actions_are_tanh_of_the_gaussian_in_env_units(squashed):
    policy = squashed.policy
    obs = th.randn(16, 3, generator=th.Generator().manual_seed(1)) * 3
    with th.no_grad():
        mean, _ = policy.distribution(obs)
        mean = mean * 50  # far past the bounds: the tanh keeps the actions distinct and inside them
        deterministic = policy.squash(mean)
    assert th.all(deterministic.abs() <= 1.0)
    actions, _ = squashed.predict(obs.numpy(), deterministic=True)
    with th.no_grad():
        expected = 2.0 * th.tanh(policy.distribution(obs)[0])  # Pendulum's bounds are [-2, 2]
    np.testing.assert_allclose(actions, expected.numpy(), rtol=1e-5, atol=1e-6)
    stochastic, _ = squashed.predict(obs.numpy(), deterministic=False)
    assert np.all(np.abs(stochastic) <= 2.0) and not np.allclose(stochastic, actions)


def test_the_critic_and_objectives_see_the_squashed_samples(squashed):
    model = squashed
    data = model.replay_buffer.sample(8)
    th.manual_seed(0)
    target = model._target_pass(data)
    th.testing.assert_close(target.actions, th.tanh(target.sampled))
    policy = model.policy
    with th.no_grad():
        features = policy.extract_features(data.next_observations, policy.critic_features_extractor_target)
        logits = policy.critic_target(features.expand(len(target.actions), *features.shape), target.actions)
        q = th.softmax(logits[..., 0, :].float(), dim=-1) @ policy.atoms  # [N, B]
    th.testing.assert_close(target.q_values[0], q, rtol=1e-4, atol=1e-5)


def test_pathwise_step_goes_through_the_tanh(squashed):
    model = squashed
    policy = model.policy
    obs = model.replay_buffer.sample(8).next_observations
    config = model._update_config()
    mean = th.full((8, 1), 30.0, requires_grad=True)  # deep in the tanh's flat part
    (grad,) = th.autograd.grad(pathwise_loss(policy, obs, mean, th.full_like(mean, 1e-6), th.ones(2), config), mean)
    assert grad.abs().max() < 1e-6  # d tanh / du ~ 4 exp(-60): no pull past the bound
    mean = th.zeros((8, 1), requires_grad=True)
    (grad,) = th.autograd.grad(pathwise_loss(policy, obs, mean, th.full_like(mean, 1e-6), th.ones(2), config), mean)
    assert grad.abs().max() > 0


def test_save_load_and_teacher_density(squashed, tmp_path):
    squashed.save(tmp_path / "m")
    loaded = MOMPO.load(tmp_path / "m", device="cpu")
    assert loaded.policy.squash_actions is True
    teacher = Teacher.load(tmp_path / "m.zip")
    assert teacher.squashed
    gen = th.Generator().manual_seed(0)
    obs = th.randn(32, 3, generator=gen)
    actions = th.rand(32, 1, generator=gen) * 1.8 - 0.9  # normalised units, inside (-1, 1)
    with th.no_grad():
        mean, std = squashed.policy.distribution(obs)
    th.testing.assert_close(teacher.log_prob(obs, actions), squashed_log_prob(mean, std, actions), rtol=1e-4, atol=1e-4)


def test_an_unsquashed_teacher_keeps_the_plain_density(tmp_path):
    model = small_model(seed=0)
    model.save(tmp_path / "m")
    assert not Teacher.load(tmp_path / "m.zip").squashed


def test_every_learner_takes_a_squashed_teachers_density_before_the_tanh(squashed, tmp_path):
    """For a tanh learner, Q_T is log N_T(atanh a): the teacher's Gaussian in the learner's Gaussian
    space, with no log-Jacobian term that grows without bound near the action bounds; an unsquashed
    learner's (in-bounds) actions get the same density."""
    squashed.save(tmp_path / "t")
    teacher = Teacher.load(tmp_path / "t.zip")
    learner = small_model(seed=1, policy_kwargs=SQUASH, action_penalty_epsilon=None, teachers={"t": teacher})
    plain = small_model(seed=1, action_penalty_epsilon=None, teachers={"t": teacher})
    objective, unsquashed_objective = learner.value_objectives[0], plain.value_objectives[0]
    assert objective.pre_tanh and unsquashed_objective.pre_tanh
    gen = th.Generator().manual_seed(0)
    obs = th.randn(16, 3, generator=gen)
    u = th.randn(5, 16, 1, generator=gen) * 2
    actions = th.tanh(u)
    with th.no_grad():
        mean, std = teacher.distribution(obs)
    expected = th.distributions.Normal(mean, std).log_prob(u).sum(-1)  # [5, 16]
    th.testing.assert_close(objective.q_values(obs, actions), expected, rtol=1e-3, atol=1e-3)
    th.testing.assert_close(unsquashed_objective.q_values(obs, actions), expected, rtol=1e-3, atol=1e-3)
