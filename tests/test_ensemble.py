"""``policy_kwargs.n_critics``: independent critics, the lowest member's Q for the target,
the E-step and the pathwise step (clipped double Q)."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from helpers import pathwise_loss, same_params, small_model

from mompo_sb3 import MOMPO, Teacher
from mompo_sb3.losses import categorical_cross_entropy, categorical_l2_project
from mompo_sb3.policies import CriticEnsemble
from mompo_sb3.update import update_losses

ENCODED = {"width": 16, "blocks": 1, "expansion": 2}


@pytest.fixture(scope="module", params=["mlp", "encoded"])
def twin(request):
    policy_kwargs = dict(net_arch=dict(pi=[32, 32], qf=[32, 32]), n_critics=2, atom_spacing="symlog", v_min=-1700.0, v_max=0.0)
    if request.param == "encoded":
        policy_kwargs.update(critic_encoder=ENCODED, net_arch=dict(pi=[32, 32], qf=[32]))
    model = small_model(seed=0, policy_kwargs=policy_kwargs, reparam_weight=1.0,
                        bf16="target", compile="none")  # fmt: skip
    model.learn(150)
    return model


def _member_q(policy, critic, observations, actions):  # -> [C, ...] task Q of each member
    features = policy.extract_features(observations, policy.critic_features_extractor_target)
    out = []
    for member in critic.members:
        logits = member.forward_samples(features, actions) if actions.dim() == 3 else member(features, actions)
        out.append(th.softmax(logits[..., 0, :].float(), dim=-1) @ policy.atoms)
    return th.stack(out)


def test_members_are_independent_and_bad_counts_named(twin):
    critic = twin.policy.critic
    assert isinstance(critic, CriticEnsemble) and critic.n_members == 2 and critic.n_heads == 2
    first, second = (dict(m.named_parameters()) for m in critic.members)
    assert any(not th.equal(first[k], second[k]) for k in first)
    assert small_model(seed=0).policy.n_critics == 1
    for bad in (0, 2.5, True, 11):
        with pytest.raises(ValueError, match=f"n_critics must be an integer from 1 to 10, got {bad!r}"):
            small_model(seed=0, policy_kwargs=dict(n_critics=bad))


def test_target_and_estep_take_the_lowest_member(twin):
    model, policy = twin, twin.policy
    data = model.replay_buffer.sample(16)
    th.manual_seed(0)
    model.bf16_target = False  # the fp32 target critic, for an exact reference
    model._update, model._low_precision_target = None, None
    try:
        target = model._target_pass(data)
    finally:
        model.bf16_target = True
        model._update, model._low_precision_target = None, None
    with th.no_grad():
        q = _member_q(policy, policy.critic_target, data.next_observations, target.actions)  # [C, N, B]
        th.testing.assert_close(target.q_values[0], q.min(dim=0).values, rtol=1e-4, atol=1e-4)
        assert bool((q[0] != q[1]).any())
        # the bootstrap: the mixture over the samples of the lower member's distribution
        features = policy.extract_features(data.next_observations, policy.critic_features_extractor_target)
        probs = th.stack([th.softmax(m.forward_samples(features, target.actions)[..., 0, :].float(), dim=-1)
                          for m in policy.critic_target.members])  # [C, N, B, A]  # fmt: skip
        chosen = th.where((q[0] <= q[1]).unsqueeze(-1), probs[0], probs[1]).mean(dim=0)  # [B, A]
        discounts = (model.gamma**model.n_steps if data.discounts is None else data.discounts) * (1 - data.dones)
        expected = categorical_l2_project(chosen.unsqueeze(1), data.rewards[:, :1], discounts.reshape(-1, 1),
                                          policy.atoms, uniform=False)  # fmt: skip
    th.testing.assert_close(target.target_probs, expected, rtol=1e-4, atol=1e-5)


def test_every_member_learns_the_target_at_one_critics_scale(twin):
    model, policy = twin, twin.policy
    data = model.replay_buffer.sample(16)
    target = model._target_pass(data)
    config = model._update_config()
    losses, _ = update_losses(policy, data.observations, data.actions, data.next_observations, target, config)
    features = policy.extract_features(data.observations, policy.critic_features_extractor)
    with th.autocast("cpu", dtype=th.bfloat16, enabled=config.bf16_critic):
        per_member = [categorical_cross_entropy(m(features, data.actions).float(), target.target_probs)
                      for m in policy.critic.members]  # fmt: skip
    th.testing.assert_close(losses.critic_loss, sum(per_member), rtol=1e-4, atol=1e-5)


def test_pathwise_step_follows_the_lowest_member(twin):
    model, policy = twin, twin.policy
    config = model._update_config()
    obs = model.replay_buffer.sample(8).next_observations
    with th.no_grad():
        mean0, _ = policy.actor(policy.extract_features(obs, policy.actor_features_extractor))
    mean0 = mean0.clamp(-0.8, 0.8)
    mean = mean0.clone().requires_grad_(True)
    eta = th.tensor([0.5, 1.0])
    assert not config.bf16_critic
    loss = pathwise_loss(policy, obs, mean, th.full_like(mean, 1e-6), eta, config)
    (grad,) = th.autograd.grad(loss, mean)
    point = mean0.clone().requires_grad_(True)
    features = policy.extract_features(obs, policy.critic_features_extractor)
    q = th.stack([th.softmax(m(features, point)[:, 0].float(), dim=-1) @ policy.atoms for m in policy.critic.members])
    (dq,) = th.autograd.grad(q.min(dim=0).values.sum(), point)
    th.testing.assert_close(grad, -dq / 0.5 / len(obs), rtol=1e-3, atol=1e-6)


def test_save_load_and_teacher(twin, tmp_path):
    twin.save(tmp_path / "m")
    loaded = MOMPO.load(tmp_path / "m", device="cpu")
    assert loaded.policy.n_critics == 2 and isinstance(loaded.policy.critic, CriticEnsemble)
    assert same_params({k: v for k, v in twin.policy.state_dict().items()},
                       {k: v for k, v in loaded.policy.state_dict().items()})  # fmt: skip
    teacher = Teacher.load(tmp_path / "m.zip")
    obs = th.randn(4, 3)
    th.testing.assert_close(teacher.distribution(obs)[0], twin.policy.distribution(obs)[0])


def test_teacher_training_critic_check_reads_the_lowest_member(twin):
    import gymnasium as gym

    from mompo_teachers.train import critic_check

    env = gym.make("Pendulum-v1")
    th.manual_seed(3)
    q, mc_return = critic_check(twin, env, seed=5)
    # the same stochastic episode again, by hand: the first half of its (state, action) pairs
    th.manual_seed(3)
    obs, _ = env.reset(seed=5)
    observations, actions, done = [], [], False
    while not done:
        action, _ = twin.predict(obs, deterministic=False)
        observations.append(obs)
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        done = terminated or truncated
    keep = len(observations) // 2
    policy = twin.policy
    obs_t = th.as_tensor(np.asarray(observations[:keep]), dtype=th.float32)
    act_t = th.as_tensor(policy.scale_action(np.asarray(actions[:keep])), dtype=th.float32)
    with th.no_grad():
        features = policy.extract_features(obs_t, policy.critic_features_extractor)
        logits = twin.critic(features, act_t).float().view(keep, 2, -1, policy.n_atoms)[:, :, 0]
        per_member = th.softmax(logits, dim=-1) @ policy.atoms  # [B, 2]
    assert q == pytest.approx(per_member.min(dim=1).values.mean().item(), rel=1e-5, abs=1e-5)
    assert q < per_member.mean(dim=0).max().item()  # not the higher member's alone
    assert mc_return < 0  # Pendulum's rewards are negative
