"""The critic's action sensitivity at a checkpoint: the mean norm of dQ/du (u the pre-tanh sample of the policy, Q
the lowest member's) at the states of one episode, against the entropy term's alpha * ||d log pi / du||. Usage: python docs/results/humanoid-stand/scripts/critic_action_gradient.py ZIP [ZIP ...]
(checkpoints of humanoid-stand runs with action_repeat=2; the states of one stochastic 256-step episode, seed 123)."""

import sys

import gymnasium as gym
import numpy as np
import torch as th

import mompo_envs  # noqa: F401
from mompo_sb3 import MOMPO

th.set_num_threads(1)
env = gym.make("mompo/humanoid-stand-v0", action_repeat=2)
for path in sys.argv[1:]:
    model = MOMPO.load(path, device="cpu")
    obs, _ = env.reset(seed=123)
    states = []
    for _ in range(256):
        states.append(obs)
        action, _ = model.predict(obs, deterministic=False)
        obs, *_ = env.step(action)
    p = model.policy
    o = th.as_tensor(np.array(states), dtype=th.float32)
    with th.no_grad():
        mean, std = p.distribution(o)
        feats = p.extract_features(o, p.critic_features_extractor)
    u = (mean + std * th.randn_like(mean)).requires_grad_(True)
    a = p.squash(u)
    q = p.lowest_q(p.critic(feats, a))
    (ga,) = th.autograd.grad(q.sum(), u, retain_graph=True)
    logp = p.action_log_prob(u, mean, std)
    (gl,) = th.autograd.grad(logp.sum(), u)
    alpha = p.log_entropy_coef.exp().item()
    print(
        f"{path.split('/')[-3][:45]:45s} {path.split('_')[-2]:>7s} |dQ/du| {ga.norm(dim=-1).mean():.4g}  "
        f"alpha|dlogpi/du| {alpha * gl.norm(dim=-1).mean():.4g}  alpha {alpha:.3g}  Q {q.mean():.3g}  "
        f"std {std.mean():.3f}  |mean| {mean.abs().mean():.3f}"
    )
