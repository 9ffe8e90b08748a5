"""Shared test helpers: a small, fast MOMPO configuration, parameter snapshots and a seeded evaluation."""

from __future__ import annotations

import gymnasium as gym
import torch as th
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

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


def seeded_return(model, env_id="Pendulum-v1", n_eval_episodes=10, seed=12345):
    """Mean deterministic return of ``model`` over ``n_eval_episodes`` episodes whose initial states come from
    ``seed``: an unseeded evaluation env draws them from OS entropy, so a learning test's return (Pendulum's
    ranges from ~-1 to ~-1500 with the start angle) would differ from run to run of one trained model."""
    env = DummyVecEnv([lambda: Monitor(gym.make(env_id))])
    env.seed(seed)
    mean_return, _ = evaluate_policy(model, env, n_eval_episodes=n_eval_episodes, deterministic=True)
    env.close()
    return float(mean_return)
