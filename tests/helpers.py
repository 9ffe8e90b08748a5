"""Shared test helpers: a small, fast MOMPO configuration, parameter snapshots."""

from __future__ import annotations

import torch as th

from mompo_sb3 import MOMPO

SMALL = dict(
    policy_kwargs=dict(net_arch=dict(pi=[32, 32], qf=[32, 32])),
    learning_starts=50,
    batch_size=32,
    buffer_size=5000,
    train_freq=1,
    n_action_samples=8,
    target_update_period=10,
)


def small_model(env="Pendulum-v1", **kwargs):
    config = {**SMALL, **kwargs}
    return MOMPO("MlpPolicy", env, **config)


def params_of(model):
    return {k: v.detach().clone() for k, v in model.policy.state_dict().items()}


def same_params(a, b):
    return all(th.equal(a[k], b[k]) for k in a)


def squashed_log_prob(mean, std, actions):
    """torch's own density of ``tanh(u)``, ``u ~ N(mean, std)``, at ``actions`` [B, D] -> [B] (the reference
    for a squashed policy's or teacher's log-density)."""
    return th.distributions.TransformedDistribution(
        th.distributions.Normal(mean, std), [th.distributions.TanhTransform()]
    ).log_prob(actions).sum(-1)  # fmt: skip


def pathwise_loss(policy, next_observations, mean, stddev, temperatures, config):
    """The pathwise step's loss (:func:`mompo_sb3.update.pathwise_step`)."""
    from mompo_sb3.update import pathwise_step

    return pathwise_step(policy, next_observations, mean, stddev, temperatures, config)
