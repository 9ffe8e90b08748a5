"""One MO-MPO gradient update as plain functions over networks and tensors.

:class:`~mompo_sb3.MOMPO` keeps SB3's plumbing (replay, logging, saving) and calls these;
``docs/algorithm.md`` describes the algorithm they implement. Shape letters: B states in the
batch, N sampled actions per state, D action dimensions, R reward objectives (critic heads),
K objectives in all (R reward objectives, then the value objectives), L objectives with
learned (per-state) bounds, A atoms of the categorical support.

An update is three steps:

1. :func:`target_pass` (no gradient): N samples of the target policy at s', the target
   critic on the B x N pairs, the projected n-step critic target, and every objective's Q on
   the samples (:class:`TargetPass`). Its network part, :func:`target_distributions`, is
   what ``compile="update"`` compiles.
2. :func:`update_losses`: the critic's cross-entropy, the E-step (:func:`estep`, one temperature
   dual per objective with a fixed bound, a per-state bisection for learned bounds), the
   M-step's weighted likelihood under decoupled KL trust regions (with ``reparam_weight`` > 0,
   plus :func:`pathwise_step`, a pathwise estimate of the task's M-step gradient). Returns the named losses
   (:class:`Losses`, summed for one backward pass) and the named statistics (a dict), so a
   statistic's name and value cannot drift apart.
3. The optimizer steps, in ``MOMPO._gradient_step`` (after the non-finite check).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import torch as th

from mompo_sb3.losses import (
    categorical_cross_entropy,
    categorical_l2_project,
    gaussian_log_prob,
    learned_epsilon_estep,
    learned_epsilon_objective,
    mstep_loss,
    temperature_dual,
)

#: Statistics that hold one value per objective, or per objective with a learned bound (logged ``<name>/<stat>``).
PER_OBJECTIVE_STATS = ("temperature", "kl_q_rel", "q_mean")
PER_LEARNED_STATS = ("epsilon",)


@dataclass(frozen=True)
class UpdateConfig:
    """What an update needs besides the networks and the batch (fixed for a model's lifetime)."""

    epsilons: th.Tensor  # [K] KL bounds (|epsilon| for negative teacher bounds)
    fixed_index: th.Tensor  # [K - L] objectives with a fixed bound
    learned_index: th.Tensor  # [L] objectives whose bound the policy chooses per state
    reward_columns: th.Tensor  # [R] which reward column each critic head learns
    n_objectives: int
    n_action_samples: int
    epsilon_mean: float
    epsilon_stddev: float
    bf16_critic: bool
    device_type: str
    reparam_weight: float = 0.0  # beta of the pathwise task term (0: the paper's MO-MPO)
    #: the N samples at s' are the current policy's (SAC's bootstrap), not the target policy's
    online_bootstrap: bool = False
    #: the M-step's trust regions bound the KL from the target policy even where the samples are the current
    #: policy's (``MOMPO(trust_region_policy="target")``; with target samples the two are the same policy)
    trust_target: bool = False

    @property
    def has_learned_bounds(self) -> bool:
        return bool(self.learned_index.numel())


class TargetPass(NamedTuple):
    """The target networks' output for one batch (no gradient)."""

    sampled: th.Tensor  # [N, B, D] samples of the target policy's Gaussian at s' (normalised units)
    mean_old: th.Tensor  # [B, D] target policy at s'
    stddev_old: th.Tensor  # [B, D]
    target_probs: th.Tensor  # [B, R, A] projected n-step target of each critic head ([B, R, 1]: the value, scalar critic)
    q_values: th.Tensor  # [K, N, B] every objective's Q on the samples (the first R from the target critic)
    actions: th.Tensor  # [N, B, D] the samples as actions: ``policy.squash(sampled)`` (the same tensor without tanh)
    #: the target policy at s' where the trust regions are measured from it and the samples are the current
    #: policy's (``trust_target`` with ``online_bootstrap``); None: the trust regions' policy is the sampling one
    reference: tuple[th.Tensor, th.Tensor] | None = None


class EStep(NamedTuple):
    """The E-step over all objectives."""

    weights: th.Tensor  # [N, B] sum over objectives of the improved distributions q_k (no gradient)
    temperature_loss: th.Tensor  # scalar, gradient to the fixed-bound temperatures
    epsilon_loss: th.Tensor  # scalar, gradient to the learned bounds (0 without them)
    temperatures: th.Tensor  # [K] for the logs (learned bounds: the batch mean of the per-state temperatures)
    kl_rel: th.Tensor  # [K] KL(q_k || pi_old) / epsilon_k, healthy ~1
    learned_bounds: th.Tensor  # [L] the batch mean of the learned bounds


class Losses(NamedTuple):
    """The update's losses, summed for one backward pass (each routes its gradient by stop-gradients)."""

    critic_loss: th.Tensor
    policy_loss: th.Tensor
    kl_penalty: th.Tensor
    alpha_loss: th.Tensor
    temperature_loss: th.Tensor
    epsilon_loss: th.Tensor
    reparam_loss: th.Tensor

    def stacked(self) -> th.Tensor:  # [7]
        return th.stack(list(self))


def target_distributions(
    policy,
    critic_samples: Callable[[th.Tensor, th.Tensor], th.Tensor],
    next_observations,
    rewards: th.Tensor,  # [B, R] n-step returns of the reward objectives
    discounts: th.Tensor,  # [B] gamma^n * (1 - done)
    noise: th.Tensor,  # [N, B, D] standard normal
    online_bootstrap: bool = False,
    trust_target: bool = False,
) -> TargetPass:
    """The target policy's samples at s', and the target critic's Q on them and projected target.

    ``critic_samples(features [B, F], actions [N, B, D]) -> logits [N, B, R, A]`` evaluates the
    target critic (fp32, or its bf16 form). One set of N samples serves both the bootstrap
    (the mixture of the critic's distributions over the samples) and the E-step, as acme does.
    ``q_values`` holds the R reward objectives only; :func:`target_pass` adds the others.

    ``online_bootstrap`` (``MOMPO(bootstrap_policy="online")``): the samples, and ``mean_old`` and
    ``stddev_old``, are the current policy's (SAC's bootstrap), not the target policy's; with ``trust_target``
    the target policy's distribution comes too (``reference``), for the M-step's trust regions.
    """
    mean_old, stddev_old = policy.distribution(next_observations, target=not online_bootstrap)  # [B, D]
    reference = policy.distribution(next_observations, target=True) if online_bootstrap and trust_target else None
    sampled = mean_old + stddev_old * noise  # [N, B, D]
    actions = policy.squash(sampled)  # [N, B, D]
    features = policy.extract_features(next_observations, policy.critic_features_extractor_target)  # [B, F]
    logits = critic_samples(features, actions)  # [N, B, C * R, A] (C critics, member-major; A = 1 scalar critic)
    n_critics = policy.n_critics
    if policy.scalar_critic:  # per sample and objective, the lowest member's Q (clipped double Q)
        q_lowest = logits[..., 0].float().view(*logits.shape[:2], n_critics, -1).min(dim=2).values  # [N, B, R]
        q_reward = q_lowest.permute(2, 0, 1)  # [R, N, B]
        # r + gamma^n * mean_N Q(s', a_i): the squared-error target, [B, R, 1]
        target_probs = (rewards + discounts.unsqueeze(-1) * q_lowest.mean(dim=0)).unsqueeze(-1)
        return TargetPass(sampled, mean_old, stddev_old, target_probs, q_reward, actions, reference)
    atoms = policy.atoms  # [A]
    probs = th.softmax(logits.float(), dim=-1)  # [N, B, C * R, A]
    probs = probs.view(*probs.shape[:2], n_critics, -1, probs.shape[-1])  # [N, B, C, R, A]
    q_members = probs @ atoms  # [N, B, C, R]
    if n_critics > 1:  # per sample and objective, the member with the lowest Q (clipped double Q)
        lowest = q_members.argmin(dim=2, keepdim=True)  # [N, B, 1, R]
        probs = probs.gather(2, lowest.unsqueeze(-1).expand(-1, -1, -1, -1, probs.shape[-1]))  # [N, B, 1, R, A]
        q_members = q_members.gather(2, lowest)  # [N, B, 1, R]
    probs, q_reward = probs.squeeze(2), q_members.squeeze(2).permute(2, 0, 1)  # [N, B, R, A], [R, N, B]
    bootstrap = probs.mean(dim=0)  # [B, R, A]: the mixture over the N samples
    target_probs = categorical_l2_project(
        bootstrap, rewards, discounts.unsqueeze(-1).expand_as(rewards), atoms, uniform=policy.atom_spacing == "linear"
    )
    return TargetPass(sampled, mean_old, stddev_old, target_probs, q_reward, actions, reference)


@th.no_grad()
def target_pass(distributions: Callable[..., TargetPass], value_objectives: Sequence, data, config: UpdateConfig,
                gamma: float) -> TargetPass:  # fmt: skip
    """:func:`target_distributions` (possibly compiled, as ``distributions(next_obs, rewards, discounts,
    noise)``) on a replay batch, with the value objectives' Q on the same samples appended."""
    gamma_n = data.discounts if data.discounts is not None else gamma
    discounts = (gamma_n * (1.0 - data.dones)).squeeze(-1)  # [B]
    rewards = data.rewards.index_select(1, config.reward_columns)  # [B, R]
    batch, action_dim = data.actions.shape
    noise = th.randn((config.n_action_samples, batch, action_dim), device=data.actions.device)  # [N, B, D]
    result = distributions(data.next_observations, rewards, discounts, noise)
    others = value_objective_q(value_objectives, data.next_observations, result.actions, result.sampled,
                               result.mean_old, result.stddev_old)  # fmt: skip
    return result._replace(q_values=th.cat([result.q_values, *(q.unsqueeze(0) for q in others)], dim=0))  # [K, N, B]


def value_objective_q(value_objectives: Sequence, observations, actions: th.Tensor, sampled: th.Tensor,
                      mean_old: th.Tensor, stddev_old: th.Tensor) -> list[th.Tensor]:  # fmt: skip
    """Each value objective's Q [N, B] on ``actions = squash(sampled)``, the samples [N, B, D] of
    ``N(mean_old, stddev_old)``. A teacher's ``log_ratio`` form subtracts the samples' log-density, taken where
    the teacher's is (before the tanh) and computed once for all such teachers."""
    q_values, old_log_prob = [], None
    for objective in value_objectives:
        q = objective.q_values(observations, actions)  # [N, B]
        if getattr(objective, "subtracts_old_log_prob", False):  # a teacher's log_ratio form: log pi_T - log pi_old
            if old_log_prob is None:
                old_log_prob = gaussian_log_prob(sampled, mean_old, stddev_old)
            q = q - objective.sign * old_log_prob
        q_values.append(q)
    return q_values


def estep(
    q_values: th.Tensor,  # [K, N, B]
    temperatures: th.Tensor,  # [K] with gradient
    config: UpdateConfig,
    epsilon_head: Callable[[], th.Tensor] | None = None,  # -> [B, L] per-state bounds, with gradient
) -> EStep:
    """One temperature dual per fixed-bound objective; a per-state temperature for each learned bound.

    The combined weights are the sum of the q_k. With learned bounds, their learning signal is
    the task value of the combined improved distribution (:func:`learned_epsilon_objective`).
    """
    if not config.has_learned_bounds:
        fixed = temperature_dual(q_values, temperatures, config.epsilons)
        zero = th.zeros((), device=q_values.device)
        return EStep(fixed.weights.sum(dim=0), fixed.temperature_loss, zero, temperatures.detach(),
                     fixed.kl / config.epsilons, config.epsilons[config.learned_index])  # fmt: skip
    if epsilon_head is None:
        raise ValueError("objectives with learned bounds need the policy's epsilon head")
    fixed_index, learned_index = config.fixed_index, config.learned_index
    fixed = temperature_dual(q_values[fixed_index], temperatures[fixed_index], config.epsilons[fixed_index])
    learned = learned_epsilon_estep(q_values[learned_index], epsilon_head())
    fixed_weights = fixed.weights.sum(dim=0)  # [N, B]
    weights = fixed_weights + learned.weights.detach().sum(dim=0)  # [N, B]
    epsilon_loss = -learned_epsilon_objective(learned.weights, fixed_weights, q_values[0], config.n_objectives)
    all_temperatures = temperatures.detach().clone()
    all_temperatures[learned_index] = learned.temperatures.mean(dim=1)
    all_kl = th.zeros_like(config.epsilons)
    all_kl[fixed_index] = fixed.kl
    all_kl[learned_index] = learned.kl
    bounds = config.epsilons.clone()
    bounds[learned_index] = learned.epsilons.detach().mean(dim=0)
    return EStep(weights, fixed.temperature_loss, epsilon_loss, all_temperatures, all_kl / bounds.clamp_min(1e-8),
                 bounds[learned_index])  # fmt: skip


def pathwise_step(policy, next_observations, mean: th.Tensor, stddev: th.Tensor, temperatures: th.Tensor,
                  config: UpdateConfig) -> th.Tensor:  # fmt: skip
    """``-beta * mean_B Q_task(s', mu + sigma * eps) / eta_task``: the pathwise estimate of the task's M-step gradient.

    The M-step's weighted likelihood of ``q_task ∝ pi_old exp(Q / eta)`` has, for small steps, the
    gradient of ``E_pi[Q] / eta`` estimated from the N samples by their likelihood ratios (a
    score-function estimate, noisy in many action dimensions). This term estimates the same
    gradient through the critic's action gradient (one reparameterised sample per state, as SAC
    does), at the same scale ``1 / eta`` (the task temperature, a constant here), so it adds a
    step of the size MO-MPO's own takes and inherits its scale invariance. The gradient reaches
    the policy only: the online critic is evaluated with detached weights and features.

    ``temperatures`` is the E-step's ``[K]`` (detached here; the task's is the first).
    """
    with th.no_grad():
        features = policy.extract_features(next_observations, policy.critic_features_extractor)  # [B, F]
    samples = mean + stddev * th.randn_like(mean)  # [B, D]
    actions = policy.squash(samples)  # [B, D]
    weights = {name: value.detach() for name, value in policy.critic.named_parameters()}
    with th.autocast(config.device_type, dtype=th.bfloat16, enabled=config.bf16_critic):
        logits = th.func.functional_call(policy.critic, weights, (features, actions))  # [B, R, A]
    temperatures = temperatures.detach().reshape(-1)  # [K] (a scalar: the task's alone)
    q_task = policy.lowest_q(logits)  # [B]: the lowest member's task Q, as SAC's actor
    return -config.reparam_weight * (q_task / temperatures[0]).mean()


def update_losses(policy, observations, actions: th.Tensor, next_observations, target: TargetPass,
                  config: UpdateConfig) -> tuple[Losses, dict[str, th.Tensor]]:  # fmt: skip
    """The update's losses and its statistics (no gradient) on one batch, given its :class:`TargetPass`.

    Statistics: scalars ``kl_mean``, ``kl_stddev``, ``alpha_mean``, ``alpha_stddev``,
    ``policy_stddev`` (batch and dimension means), and the vectors of :data:`PER_OBJECTIVE_STATS` ([K]) and
    :data:`PER_LEARNED_STATS` ([L]).
    """
    # Critic: cross-entropy of the online critic against the projected target.
    critic_features = policy.extract_features(observations, policy.critic_features_extractor)
    with th.autocast(config.device_type, dtype=th.bfloat16, enabled=config.bf16_critic):
        critic_logits = policy.critic(critic_features, actions)  # [B, C * R, A]
    # Every member learns the same target; times C, so that each member's loss keeps the scale of one critic's.
    n_critics = policy.n_critics
    targets = target.target_probs.repeat(1, n_critics, 1)  # [B, C * R, A]
    if policy.scalar_critic:  # SAC's: half the squared error, summed over the members
        critic_loss = 0.5 * (critic_logits.float() - targets).square().mean() * n_critics
    else:
        critic_loss = categorical_cross_entropy(critic_logits.float(), targets) * n_critics

    # M-step inputs: the online policy at s' (its encoder output feeds learned bounds).
    actor_features = policy.extract_features(next_observations, policy.actor_features_extractor)
    mean, stddev, hidden = policy.actor.forward_with_hidden(actor_features)  # [B, D], [B, D], [B, W]

    e = estep(target.q_values, policy.duals.temperatures(), config, lambda: policy.actor.epsilon_head(hidden.detach()))

    # M-step: weighted maximum likelihood with decoupled trust regions.
    alpha_mean, alpha_stddev = policy.duals.alphas()
    mstep = mstep_loss(
        target.sampled, e.weights, mean, stddev, target.mean_old, target.stddev_old, alpha_mean, alpha_stddev,
        config.epsilon_mean, config.epsilon_stddev, target.reference,
    )  # fmt: skip
    zero = th.zeros((), device=critic_loss.device)
    reparam_loss = zero
    if config.reparam_weight > 0:
        reparam_loss = pathwise_step(policy, next_observations, mean, stddev, e.temperatures, config)
    losses = Losses(critic_loss, mstep.policy_loss, mstep.kl_penalty, mstep.alpha_loss, e.temperature_loss,
                    e.epsilon_loss, reparam_loss)  # fmt: skip
    stats = {
        "kl_mean": mstep.kl_mean.detach().mean(),
        "kl_stddev": mstep.kl_stddev.detach().mean(),
        "alpha_mean": alpha_mean.detach().mean(),
        "alpha_stddev": alpha_stddev.detach().mean(),
        "policy_stddev": stddev.detach().mean(),
        "temperature": e.temperatures,
        "kl_q_rel": e.kl_rel,
        "q_mean": target.q_values.mean(dim=(1, 2)),
        "epsilon": e.learned_bounds,
    }
    return losses, stats


def stat_names(stats: dict[str, th.Tensor], objective_names: Sequence[str], learned_names: Sequence[str]):
    """(log name, value) for every statistic: vectors are spread over their objectives' names."""
    for name, value in stats.items():
        if name in PER_OBJECTIVE_STATS:
            yield from ((f"{o}/{name}", v) for o, v in zip(objective_names, value.tolist(), strict=True))
        elif name in PER_LEARNED_STATS:
            yield from ((f"{o}/{name}", v) for o, v in zip(learned_names, value.tolist(), strict=True))
        else:
            yield name, value.item()


__all__ = [
    "PER_LEARNED_STATS",
    "PER_OBJECTIVE_STATS",
    "EStep",
    "Losses",
    "TargetPass",
    "UpdateConfig",
    "estep",
    "pathwise_step",
    "stat_names",
    "target_distributions",
    "target_pass",
    "update_losses",
    "value_objective_q",
]
