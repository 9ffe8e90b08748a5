"""The bf16 target-critic snapshot agrees with the fp32 critic and follows target updates."""

from __future__ import annotations

import torch as th

from mompo_sb3 import MOMPO
from mompo_sb3.policies import DistributionalCritic, LowPrecisionCritic


def test_low_precision_critic_matches_fp32():
    th.manual_seed(0)
    critic = DistributionalCritic(6, 2, [64, 64, 32], n_heads=2, n_atoms=11).requires_grad_(False)
    with th.no_grad():
        critic.logits.weight.normal_(0, 0.3)  # logits of order 1, as after training
    features, actions = th.randn(16, 6), th.randn(5, 16, 2) * 1.5
    reference = critic(features.expand(5, 16, 6), actions)
    fast = LowPrecisionCritic(critic)(features, actions)
    assert fast.shape == reference.shape == (5, 16, 2, 11)
    assert (fast - reference).abs().max() < 0.05 * reference.abs().max()
    probs_ref, probs_fast = reference.softmax(-1), fast.softmax(-1)
    assert (probs_ref - probs_fast).abs().max() < 0.02


def test_bf16_model_refreshes_its_snapshot_at_target_updates():
    model = MOMPO("MlpPolicy", "Pendulum-v1", bf16="target", learning_starts=50, batch_size=32, train_freq=1,
                  n_action_samples=4, target_update_period=10, seed=0,
                  policy_kwargs=dict(net_arch=dict(pi=[16], qf=[16])))  # fmt: skip
    model.learn(110)  # 60 updates: the last one is a target update
    assert model._n_updates % 10 == 0
    snapshot = model._low_precision_target
    assert snapshot is not None
    assert th.equal(model.critic_target.torso[0].weight, model.critic.torso[0].weight)
    w_features = model.critic_target.torso[0].weight[:, :3].t()
    assert th.allclose(snapshot.weights[0][0].float(), w_features, atol=1e-2)
    model.train(gradient_steps=5, batch_size=32)  # the online critic moves on, the snapshot does not
    assert not th.equal(model.critic_target.torso[0].weight, model.critic.torso[0].weight)
    assert th.equal(snapshot.weights[0][0].float(), w_features.to(th.bfloat16).float())
    model.train(gradient_steps=5, batch_size=32)  # a target update refreshes it
    w_features = model.critic_target.torso[0].weight[:, :3].t()
    assert th.equal(snapshot.weights[0][0], w_features.to(th.bfloat16))
