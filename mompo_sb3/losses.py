"""MO-MPO loss maths as pure functions (no module state), so each piece is testable alone.

Letters, used in every shape comment:
    B  states in a batch
    N  actions sampled per state
    D  action dimensions
    R  reward objectives (critic heads)
    A  atoms of the categorical critic support
    K  objectives

References: Abdolmaleki et al. 2020 (MO-MPO) and ``docs/algorithm.md`` sections 2-4.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch as th
import torch.nn.functional as F

# Softplus parameterisation floor for the dual variables (acme's MIN_LOG_TEMPERATURE).
DUAL_PARAMETER_FLOOR = -18.0
_DUAL_OFFSET = 1e-8


def softplus_dual(parameter: th.Tensor) -> th.Tensor:
    """A positive dual variable from its unconstrained parameter: sp(p) + 1e-8."""
    return F.softplus(parameter) + _DUAL_OFFSET


def inverse_softplus_dual(value: float) -> float:
    """The parameter p with ``softplus_dual(p) == value`` (value > 1e-8)."""
    y = value - _DUAL_OFFSET
    return y + math.log(-math.expm1(-y))  # log(exp(y) - 1), stable for large y


def inverse_softplus_dual_tensor(values: th.Tensor) -> th.Tensor:
    """:func:`inverse_softplus_dual` elementwise, floored at ``DUAL_PARAMETER_FLOOR`` (values at or below
    the offset map to the floor)."""
    y = (values - _DUAL_OFFSET).clamp_min(1e-30)
    return (y + th.log(-th.expm1(-y))).clamp_min(DUAL_PARAMETER_FLOOR)


# --------------------------------------------------------------------------- critic
def categorical_l2_project(
    next_probs: th.Tensor,  # [..., A] distribution over `atoms` at s'
    rewards: th.Tensor,  # [...] n-step return R
    discounts: th.Tensor,  # [...] gamma^n * (1 - done)
    atoms: th.Tensor,  # [A] increasing; evenly spaced unless uniform=False
    uniform: bool = True,
) -> th.Tensor:  # [..., A]
    """Project the distribution of ``R + discount * Z`` back onto ``atoms`` (Cramer / L2 projection).

    Each shifted atom z' = clip(R + discount * z_i, v_min, v_max) gives its mass to its two
    neighbouring support atoms in proportion to closeness: atom j receives
    ``p_i * max(0, 1 - |z' - z_j| / dz)``. Mass is preserved and the projected mean equals
    the mean of the clipped shifted distribution. O(A) per distribution (two scatter-adds),
    never the [..., A, A] matrix of closeness. ``uniform=False``: any increasing support (the
    neighbours found by ``searchsorted``; closeness relative to the local spacing).
    """
    if not uniform:
        return _project_nonuniform(next_probs, rewards, discounts, atoms)
    n_atoms = atoms.shape[-1]
    v_min, v_max = atoms[0], atoms[-1]
    spacing = (atoms[1] - atoms[0]).clamp_min(1e-12)  # guard a degenerate support
    shifted = (rewards.unsqueeze(-1) + discounts.unsqueeze(-1) * atoms).clamp(v_min, v_max)  # [..., A]
    position = ((shifted - v_min) / spacing).clamp(0.0, n_atoms - 1)  # fractional index in [0, A - 1]
    # upper = lower + 1 stays on the support; a NaN return keeps a valid index and NaN masses,
    # so it reaches the loss (and the non-finite check) instead of failing the scatter.
    lower = position.nan_to_num(0.0).floor().clamp(0, n_atoms - 2)
    upper_share = position - lower  # in [0, 1]: the part of p_i that goes to the upper neighbour
    lower_index = lower.long()
    next_probs = next_probs.expand(*shifted.shape[:-1], n_atoms)
    upper_mass = next_probs * upper_share
    projected = th.zeros_like(next_probs).scatter_add_(-1, lower_index, next_probs - upper_mass)
    return projected.scatter_add_(-1, lower_index + 1, upper_mass)


def _project_nonuniform(next_probs: th.Tensor, rewards: th.Tensor, discounts: th.Tensor, atoms: th.Tensor) -> th.Tensor:
    n_atoms = atoms.shape[-1]
    shifted = (rewards.unsqueeze(-1) + discounts.unsqueeze(-1) * atoms).clamp(atoms[0], atoms[-1])  # [..., A]
    upper = th.searchsorted(atoms, shifted.contiguous(), right=True).clamp(1, n_atoms - 1)  # first atom above z'
    lower_index = upper - 1
    low, high = atoms[lower_index], atoms[upper]
    upper_share = ((shifted - low) / (high - low).clamp_min(1e-12)).clamp(max=1.0)  # NaN stays NaN
    next_probs = next_probs.expand(*shifted.shape[:-1], n_atoms)
    upper_mass = next_probs * upper_share
    projected = th.zeros_like(next_probs).scatter_add_(-1, lower_index, next_probs - upper_mass)
    return projected.scatter_add_(-1, upper, upper_mass)


def make_atoms(v_min: float, v_max: float, n_atoms: int, spacing: str = "linear", scale: float = 0.01) -> th.Tensor:
    """The categorical support [A]: ``linspace(v_min, v_max)``, or ``spacing="symlog"``: evenly spaced
    in ``symlog(x) = sign(x) log(1 + |x| / scale)``, so the atoms are dense near 0 (gaps of about
    ``scale * step`` there) and about a constant ratio apart far from it: a critic that resolves
    small returns and large ones with the same number of atoms."""
    if spacing == "linear":
        return th.linspace(v_min, v_max, n_atoms)
    if spacing != "symlog":
        raise ValueError(f"atom spacing must be 'linear' or 'symlog', got {spacing!r}")
    if not (scale > 0 and math.isfinite(scale)):
        raise ValueError(f"the symlog atom scale must be a finite number > 0, got {scale!r}")

    def symlog(x: float) -> float:
        return math.copysign(math.log1p(abs(x) / scale), x)

    grid = th.linspace(symlog(v_min), symlog(v_max), n_atoms, dtype=th.float64)
    atoms = th.sign(grid) * th.expm1(grid.abs()) * scale
    atoms[0], atoms[-1] = v_min, v_max
    return atoms.float()


def categorical_cross_entropy(logits: th.Tensor, target_probs: th.Tensor) -> th.Tensor:
    """Mean over all leading dims of ``-sum_a target * log_softmax(logits)``; shapes [..., A]."""
    return -(target_probs * F.log_softmax(logits, dim=-1)).sum(dim=-1).mean()


# --------------------------------------------------------------------------- E-step
class EStepResult(NamedTuple):
    weights: th.Tensor  # [K, N, B] improved distributions q_k over the N samples, no gradient
    temperature_loss: th.Tensor  # scalar: sum_k g_k, gradient to the temperatures only
    kl: th.Tensor  # [K] mean_s KL(q_k || uniform over the samples), no gradient


def temperature_dual(
    q_values: th.Tensor,  # [K, N, B]
    temperature: th.Tensor,  # [K] (with gradient), > 0
    epsilon: th.Tensor,  # [K] KL bounds, each in (0, log N)
) -> EStepResult:
    """The E-step for K objectives at once, one temperature each.

    ``g_k = eta_k * (epsilon_k + mean_s logsumexp_j(Q_k/eta_k) - log N)``, whose gradient in
    eta_k is ``epsilon_k - KL(q_k || uniform)``; ``q_k = softmax_j(Q_k / eta_k)``.
    """
    n_samples = q_values.shape[1]
    eta = temperature[:, None, None]  # [K, 1, 1]
    tempered = q_values.detach() / eta  # [K, N, B]
    log_weights = F.log_softmax(tempered, dim=1)  # [K, N, B]
    weights = log_weights.exp().detach()
    log_normaliser = th.logsumexp(tempered, dim=1) - math.log(n_samples)  # [K, B]
    temperature_loss = (temperature * (epsilon + log_normaliser.mean(dim=1))).sum()
    kl = (weights * (log_weights.detach() + math.log(n_samples))).sum(dim=1).mean(dim=1)  # [K]
    return EStepResult(weights, temperature_loss, kl)


def per_state_temperature(
    q_values: th.Tensor,  # [N, B]
    epsilon: th.Tensor,  # [B] per-state bound, each in (0, log N)
    iterations: int = 30,
    log_bounds: tuple[float, float] = (-12.0, 12.0),
) -> th.Tensor:  # [B]
    """Solve the E-step dual separately in each state: the eta(s) with KL(q_s || uniform) = epsilon(s).

    KL(q_eta || uniform) falls monotonically from log N (eta -> 0, all mass on the best sample)
    to 0 (eta -> inf), so a bisection on log(eta) per state converges without tuning. The
    temperature is bracketed relative to the spread of Q in that state, which makes the
    solution invariant to Q -> c Q + b(s). Used for agent-chosen, per-state teacher bounds.
    """
    q = q_values.detach()
    n_samples = q.shape[0]
    centred = q - q.mean(dim=0, keepdim=True)
    scale = centred.abs().amax(dim=0).clamp_min(1e-8)  # [B]
    low = th.full_like(scale, log_bounds[0])
    high = th.full_like(scale, log_bounds[1])
    target = epsilon.detach().clamp(1e-6, math.log(n_samples) - 1e-6)
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        eta = th.exp(mid) * scale
        log_q = F.log_softmax(centred / eta, dim=0)
        kl = (log_q.exp() * (log_q + math.log(n_samples))).sum(dim=0)
        too_peaked = kl > target  # temperature too small: raise it
        low = th.where(too_peaked, mid, low)
        high = th.where(too_peaked, high, mid)
    return th.exp(0.5 * (low + high)) * scale


class LearnedEpsilonResult(NamedTuple):
    weights: th.Tensor  # [L, N, B] q_l, differentiable in the bounds (through the temperatures)
    temperatures: th.Tensor  # [L, B] per-state temperatures, no gradient
    kl: th.Tensor  # [L] mean_s KL(q_l || uniform), no gradient
    epsilons: th.Tensor  # [B, L] the bounds used


def learned_epsilon_estep(
    q_values: th.Tensor,  # [L, N, B]
    epsilons: th.Tensor,  # [B, L] per-state bounds (with gradient to whatever produced them)
    iterations: int = 30,
    min_epsilon: float = 1e-4,
) -> LearnedEpsilonResult:
    """E-step with per-state, policy-chosen bounds: a per-state temperature eta_l(s) solves
    KL(q_l(s) || uniform) = epsilon_l(s) exactly (bisection), so the bound is honoured in every state.

    The weights carry the gradient of the bound through the temperature by the implicit
    function theorem: KL(eta) = epsilon gives d eta / d epsilon = 1 / (dKL/d eta) with
    dKL/d eta = -Var_q(Q) / eta^3. ``eta`` enters the softmax as
    ``eta* + (epsilon - sg(epsilon)) * sg(d eta / d epsilon)``: its value is eta*, its gradient exact.
    """
    n_samples = q_values.shape[1]
    eps = epsilons.t().clamp(min_epsilon, math.log(n_samples) - 1e-3)  # [L, B]
    q = q_values.detach()
    with th.no_grad():
        eta = th.stack([per_state_temperature(q[i], eps[i].detach(), iterations) for i in range(q.shape[0])])  # [L, B]
        log_weights = F.log_softmax(q / eta[:, None], dim=1)  # [L, N, B]
        weights = log_weights.exp()
        mean_q = (weights * q).sum(dim=1, keepdim=True)
        variance = (weights * (q - mean_q).pow(2)).sum(dim=1).clamp_min(1e-12)  # [L, B]
        d_eta = -eta.pow(3) / variance
        kl = (weights * (log_weights + math.log(n_samples))).sum(dim=1).mean(dim=1)
    eta_with_grad = eta + (eps - eps.detach()) * d_eta
    weights_with_grad = F.softmax(q / eta_with_grad[:, None], dim=1)
    return LearnedEpsilonResult(weights_with_grad, eta, kl, eps.t())


def learned_epsilon_objective(
    learned_weights: th.Tensor,  # [L, N, B] with gradient to the bounds
    fixed_weights: th.Tensor,  # [N, B] sum of the other objectives' q_k, constants
    task_q: th.Tensor,  # [N, B] task critic's Q on the samples
    n_objectives: int,
) -> th.Tensor:
    """Expected task value of the combined improved distribution ``(sum_k q_k) / K``, per state
    standardised (so it is invariant to the scale and per-state shift of the task Q), batch mean.

    Its gradient in epsilon_l(s) is proportional to the covariance, under q_l, of the teacher's
    log-density and the task Q: a bound grows where its teacher's preferred actions are worth
    more to the task, and shrinks where they are worth less.
    """
    q = task_q.detach()
    standardised = (q - q.mean(dim=0, keepdim=True)) / q.std(dim=0, keepdim=True).clamp_min(1e-6)
    combined = (fixed_weights.detach() + learned_weights.sum(dim=0)) / n_objectives  # [N, B]
    return (combined * standardised).sum(dim=0).mean()


# --------------------------------------------------------------------------- M-step
class MStepResult(NamedTuple):
    policy_loss: th.Tensor  # scalar, weighted maximum likelihood (gradient to mean and stddev)
    kl_penalty: th.Tensor  # scalar, sum_d sg(alpha) * KL (gradient to the policy)
    alpha_loss: th.Tensor  # scalar, gradient to the alphas only
    kl_mean: th.Tensor  # [D] mean-part KL(pi_old || pi), batch mean
    kl_stddev: th.Tensor  # [D] stddev-part KL(pi_old || pi), batch mean


def gaussian_log_prob(actions: th.Tensor, mean: th.Tensor, stddev: th.Tensor) -> th.Tensor:
    """Diagonal Gaussian log-density summed over the last dim: actions [N, B, D], mean/stddev [B, D] -> [N, B]."""
    z = (actions - mean) / stddev
    return (-0.5 * z.pow(2) - stddev.log() - 0.5 * math.log(2 * math.pi)).sum(dim=-1)


def decoupled_kl(
    mean_old: th.Tensor, stddev_old: th.Tensor, mean: th.Tensor, stddev: th.Tensor
) -> tuple[th.Tensor, th.Tensor]:  # ([D], [D])
    """Per-dimension KL(pi_old || pi) split into its mean part and its stddev part, batch-averaged.

    mean part: KL(N(mu_old, s_old) || N(mu, s_old)); stddev part: KL(N(mu_old, s_old) || N(mu_old, s)).
    All inputs [B, D].
    """
    kl_mean = ((mean_old - mean).pow(2) / (2 * stddev_old.pow(2))).mean(dim=0)
    kl_stddev = (th.log(stddev / stddev_old) + stddev_old.pow(2) / (2 * stddev.pow(2)) - 0.5).mean(dim=0)
    return kl_mean, kl_stddev


def mstep_loss(
    actions: th.Tensor,  # [N, B, D] samples of pi_old (constants)
    weights: th.Tensor,  # [N, B] sum over objectives of q_k (constants)
    mean: th.Tensor,  # [B, D] online policy
    stddev: th.Tensor,  # [B, D]
    mean_old: th.Tensor,  # [B, D] target policy
    stddev_old: th.Tensor,  # [B, D]
    alpha_mean: th.Tensor,  # [D] or [1], with gradient
    alpha_stddev: th.Tensor,  # [D] or [1], with gradient
    epsilon_mean: float,
    epsilon_stddev: float,
    reference: tuple[th.Tensor, th.Tensor] | None = None,  # ([B, D], [B, D]) the trust regions' policy
) -> MStepResult:
    """Weighted maximum likelihood with decoupled mean/stddev trust regions (docs/algorithm.md, section 4).

    The fit is decoupled around the sampling policy ``(mean_old, stddev_old)``; the trust regions bound
    the KL from ``reference`` (default: that same policy; ``MOMPO(trust_region_policy="target")`` with
    online samples passes the target policy, so that the bound holds against a lagged policy).

    The fitted distribution is split: pi_mu = N(mu, sigma_old) gets gradient to the mean only,
    pi_sigma = N(mu_old, sigma) to the stddev only. The Lagrangian terms route with
    stop-gradients: the policy sees ``sg(alpha) * KL`` (which pushes KL *down*), the alphas see
    ``alpha * (epsilon - sg(KL))`` (they grow while KL exceeds epsilon).
    """
    mean_old, stddev_old = mean_old.detach(), stddev_old.detach()
    with th.no_grad():
        # Weighted sufficient statistics over the N samples, centred on mu_old so that no
        # large terms cancel: c = a - mu_old, S0 = sum_j w_j, S1 = sum_j w_j c_j, S2 = sum_j w_j c_j^2.
        centred = actions.detach() - mean_old  # [N, B, D]
        weights = weights.detach().unsqueeze(-1)  # [N, B, 1]
        s0 = weights.sum(dim=0)  # [B, 1]
        s1 = (weights * centred).sum(dim=0)  # [B, D]
        s2 = (weights * centred.pow(2)).sum(dim=0)  # [B, D]
    # sum_j w_j log N(a_j; mu, sigma_old) and sum_j w_j log N(a_j; mu_old, sigma), in closed form
    # from the statistics: the same value and gradients as summing over the samples, O(B D) instead of O(N B D).
    shift = mean - mean_old  # [B, D]
    log_norm = 0.5 * math.log(2 * math.pi)
    weighted_mean_ll = (-0.5 * (s2 - 2.0 * shift * s1 + shift.pow(2) * s0) / stddev_old.pow(2)
                        - s0 * (stddev_old.log() + log_norm)).sum(dim=-1)  # fmt: skip
    weighted_stddev_ll = (-0.5 * s2 / stddev.pow(2) - s0 * (stddev.log() + log_norm)).sum(dim=-1)  # [B]
    policy_loss = -(weighted_mean_ll + weighted_stddev_ll).mean()
    ref_mean, ref_stddev = (mean_old, stddev_old) if reference is None else (r.detach() for r in reference)
    kl_mean, kl_stddev = decoupled_kl(ref_mean, ref_stddev, mean, stddev)  # [D], [D]
    if alpha_mean.numel() == 1:  # one multiplier for all dimensions: constrain the summed KL
        kl_mean_c, kl_stddev_c = kl_mean.sum(0, keepdim=True), kl_stddev.sum(0, keepdim=True)
    else:
        kl_mean_c, kl_stddev_c = kl_mean, kl_stddev
    kl_penalty = (alpha_mean.detach() * kl_mean_c).sum() + (alpha_stddev.detach() * kl_stddev_c).sum()
    alpha_loss = (alpha_mean * (epsilon_mean - kl_mean_c.detach())).sum() + (
        alpha_stddev * (epsilon_stddev - kl_stddev_c.detach())
    ).sum()
    return MStepResult(policy_loss, kl_penalty, alpha_loss, kl_mean, kl_stddev)


__all__ = [
    "DUAL_PARAMETER_FLOOR",
    "EStepResult",
    "MStepResult",
    "categorical_cross_entropy",
    "categorical_l2_project",
    "decoupled_kl",
    "gaussian_log_prob",
    "inverse_softplus_dual",
    "make_atoms",
    "learned_epsilon_estep",
    "learned_epsilon_objective",
    "mstep_loss",
    "per_state_temperature",
    "softplus_dual",
    "temperature_dual",
]
