"""Unit tests of the MO-MPO loss maths (pure functions)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch as th

from mompo_sb3.losses import (
    categorical_l2_project,
    decoupled_kl,
    gaussian_log_prob,
    inverse_softplus_dual,
    mstep_loss,
    per_state_temperature,
    softplus_dual,
    temperature_dual,
)


@pytest.fixture(autouse=True)
def float64_default():
    """These tests compare against closed forms: run them in float64, then restore."""
    previous = th.get_default_dtype()
    th.set_default_dtype(th.float64)
    yield
    th.set_default_dtype(previous)


def solve_dual(q, epsilon, steps=3000, lr=0.05):
    """Minimise the temperature dual with Adam (as training does) until it converges."""
    parameter = th.tensor([inverse_softplus_dual(1.0)], requires_grad=True)
    optimizer = th.optim.Adam([parameter], lr=lr)
    for _ in range(steps):
        optimizer.zero_grad()
        result = temperature_dual(q[None], softplus_dual(parameter), th.tensor([epsilon]))
        result.temperature_loss.backward()
        optimizer.step()
    return softplus_dual(parameter).detach(), temperature_dual(
        q[None], softplus_dual(parameter).detach(), th.tensor([epsilon])
    )


def test_dual_gradient_is_epsilon_minus_kl():
    gen = th.Generator().manual_seed(0)
    q = th.randn(20, 64, generator=gen) * 3
    for eta_value, epsilon in [(0.5, 0.1), (2.0, 1.0), (10.0, 0.01)]:
        eta = th.tensor([eta_value], requires_grad=True)
        result = temperature_dual(q[None], eta, th.tensor([epsilon]))
        (grad,) = th.autograd.grad(result.temperature_loss, eta)
        assert grad.item() == pytest.approx(epsilon - result.kl.item(), rel=1e-9, abs=1e-12)


def test_converged_dual_matches_epsilon_and_is_invariant_to_affine_q():
    gen = th.Generator().manual_seed(1)
    q = th.randn(20, 32, generator=gen)
    epsilon = 0.1
    eta, result = solve_dual(q, epsilon)
    assert result.kl.item() == pytest.approx(epsilon, rel=1e-3)
    shift = th.randn(1, 32, generator=gen) * 100  # b(s): a per-state shift
    scale = 7.0
    eta2, result2 = solve_dual(scale * q + shift, epsilon, steps=4000, lr=0.1)
    assert eta2.item() == pytest.approx(scale * eta.item(), rel=1e-2)
    assert th.allclose(result.weights, result2.weights, atol=1e-3)
    # Linear scalarisation (softmax of Q / fixed eta) does not have this invariance.
    naive = th.softmax(q / eta, 0)
    naive_scaled = th.softmax((scale * q + shift) / eta, 0)
    assert (naive - naive_scaled).abs().max() > 0.05


def test_vectorised_dual_equals_per_objective():
    gen = th.Generator().manual_seed(2)
    q = th.randn(3, 10, 16, generator=gen)
    eta = th.tensor([0.3, 1.0, 4.0])
    eps = th.tensor([0.01, 0.1, 1.0])
    joint = temperature_dual(q, eta, eps)
    for k in range(3):
        alone = temperature_dual(q[k : k + 1], eta[k : k + 1], eps[k : k + 1])
        assert th.allclose(joint.weights[k], alone.weights[0])
        assert th.allclose(joint.kl[k], alone.kl[0])


def test_per_state_temperature_hits_each_states_bound():
    gen = th.Generator().manual_seed(3)
    q = th.randn(20, 50, generator=gen) * th.rand(1, 50, generator=gen) * 10
    epsilon = th.rand(50, generator=gen) * 2.5 + 0.01
    eta = per_state_temperature(q, epsilon, iterations=60)
    log_q = th.log_softmax(q / eta, dim=0)
    kl = (log_q.exp() * (log_q + math.log(20))).sum(0)
    assert th.allclose(kl, epsilon, rtol=1e-4, atol=1e-6)
    eta_affine = per_state_temperature(3 * q + 5, epsilon, iterations=60)
    assert th.allclose(eta_affine, 3 * eta, rtol=1e-4)


def brute_force_projection(probs, reward, discount, atoms):
    out = np.zeros_like(atoms)
    dz = atoms[1] - atoms[0]
    for p, z in zip(probs, atoms, strict=True):
        target = min(max(reward + discount * z, atoms[0]), atoms[-1])
        b = (target - atoms[0]) / dz
        low, high = int(np.floor(b)), int(np.ceil(b))
        if low == high:
            out[low] += p
        else:
            out[low] += p * (high - b)
            out[high] += p * (b - low)
    return out


def test_categorical_projection_against_brute_force():
    rng = np.random.default_rng(0)
    atoms = np.linspace(-10, 10, 51)
    for _ in range(50):
        probs = rng.dirichlet(np.ones(51))
        reward, discount = rng.uniform(-5, 5), rng.choice([0.0, 0.99, 0.9**5, 1.0])
        ours = categorical_l2_project(th.tensor(probs), th.tensor(reward), th.tensor(discount), th.tensor(atoms)).numpy()
        ref = brute_force_projection(probs, reward, discount, atoms)
        np.testing.assert_allclose(ours, ref, atol=1e-12)
        assert ours.sum() == pytest.approx(1.0)
        clipped_mean = (probs * np.clip(reward + discount * atoms, -10, 10)).sum()
        assert (ours * atoms).sum() == pytest.approx(clipped_mean, abs=1e-9)


def test_projection_batched_shapes():
    probs = th.softmax(th.randn(8, 2, 11), -1)
    out = categorical_l2_project(probs, th.randn(8, 2), th.full((8, 2), 0.9), th.linspace(0, 1, 11))
    assert out.shape == (8, 2, 11) and th.allclose(out.sum(-1), th.ones(8, 2))


def test_gaussian_log_prob_and_kl_match_torch_distributions():
    gen = th.Generator().manual_seed(4)
    mean, std = th.randn(5, 3, generator=gen), th.rand(5, 3, generator=gen) + 0.1
    actions = th.randn(7, 5, 3, generator=gen)
    ref = th.distributions.Normal(mean, std).log_prob(actions).sum(-1)
    assert th.allclose(gaussian_log_prob(actions, mean, std), ref)
    mean2, std2 = mean + 0.3, std * 1.2
    kl_mean, kl_std = decoupled_kl(mean, std, mean2, std2)
    ref_mean = th.distributions.kl_divergence(th.distributions.Normal(mean, std), th.distributions.Normal(mean2, std)).mean(0)
    ref_std = th.distributions.kl_divergence(th.distributions.Normal(mean, std), th.distributions.Normal(mean, std2)).mean(0)
    assert th.allclose(kl_mean, ref_mean) and th.allclose(kl_std, ref_std)


def test_mstep_keeps_kl_within_bounds_and_alphas_rise_on_violation():
    """Fit a Gaussian to weights that pull it far away; the trust region must hold."""
    gen = th.Generator().manual_seed(5)
    batch, dims, n = 64, 2, 20
    states = th.randn(batch, 4, generator=gen)
    net = th.nn.Linear(4, 2 * dims)
    with th.no_grad():
        net.weight.mul_(0.01)
        net.bias.zero_()

    def policy(x):
        out = net(x)
        return out[:, :dims], th.nn.functional.softplus(out[:, dims:]) + 0.1

    mean_old, std_old = (t.detach() for t in policy(states))
    actions = mean_old + std_old * th.randn(n, batch, dims, generator=gen)
    weights = th.softmax(actions.sum(-1) * 2.0, dim=0)  # prefers large actions
    alpha_params = [th.full((dims,), inverse_softplus_dual(1.0), requires_grad=True),
                    th.full((dims,), inverse_softplus_dual(10.0), requires_grad=True)]  # fmt: skip
    opt = th.optim.Adam(net.parameters(), lr=1e-3)
    dual_opt = th.optim.Adam(alpha_params, lr=5e-2)
    eps_mean, eps_std = 5e-3, 1e-4
    first_alpha = None
    for _ in range(3000):
        mean, std = policy(states)
        alpha_mean, alpha_std = softplus_dual(alpha_params[0]), softplus_dual(alpha_params[1])
        if first_alpha is None:
            first_alpha = alpha_mean.detach().clone()
        result = mstep_loss(actions, weights, mean, std, mean_old, std_old, alpha_mean, alpha_std, eps_mean, eps_std)
        opt.zero_grad()
        dual_opt.zero_grad()
        (result.policy_loss + result.kl_penalty + result.alpha_loss).backward()
        opt.step()
        dual_opt.step()
    mean, std = (t.detach() for t in policy(states))
    kl_mean, kl_std = decoupled_kl(mean_old, std_old, mean, std)
    assert (kl_mean < 2 * eps_mean).all(), kl_mean
    assert (kl_std < 2 * eps_std).all(), kl_std
    assert (kl_mean > 0.3 * eps_mean).any()  # it did move toward the weights
    assert (softplus_dual(alpha_params[0]) > first_alpha).all()  # alphas rose against the pull
    # The buggy sign (policy loss containing sg(alpha) * (eps - KL)) would push KL up:
    result = mstep_loss(actions, weights, mean_old + 0.1, std_old, mean_old, std_old, th.ones(dims), th.ones(dims), 1e-3, 1e-3)
    mean_param = (mean_old + 0.1).requires_grad_(True)
    result = mstep_loss(actions, th.full_like(weights, 1 / n), mean_param, std_old, mean_old, std_old,
                        th.ones(dims) * 100, th.ones(dims), 1e-3, 1e-3)  # fmt: skip
    (grad,) = th.autograd.grad(result.kl_penalty, mean_param)
    assert (grad > 0).all()  # descending the penalty moves the mean back toward mean_old


def test_inverse_softplus_round_trip():
    for value in (1e-4, 0.5, 10.0, 1000.0):
        assert softplus_dual(th.tensor(inverse_softplus_dual(value))).item() == pytest.approx(value, rel=1e-6)


def test_mstep_closed_form_equals_the_sum_over_samples():
    """The M-step's sufficient-statistics form gives the per-sample weighted likelihood's value and gradients."""
    gen = th.Generator().manual_seed(7)
    n, b, d = 20, 16, 5
    mean_old, stddev_old = th.randn(b, d, generator=gen), th.rand(b, d, generator=gen) * 0.5 + 1e-3
    actions = mean_old + stddev_old * th.randn(n, b, d, generator=gen)
    weights = th.softmax(th.randn(3, n, b, generator=gen), dim=1).sum(0)  # three objectives' q_k
    mean = (mean_old + 0.01 * th.randn(b, d, generator=gen)).requires_grad_(True)
    stddev = (stddev_old * (1 + 0.01 * th.rand(b, d, generator=gen))).requires_grad_(True)
    alphas = th.ones(d), th.ones(d)
    ours = mstep_loss(actions, weights, mean, stddev, mean_old, stddev_old, *alphas, 5e-3, 5e-6).policy_loss
    grads = th.autograd.grad(ours, (mean, stddev))
    direct = -(weights * (gaussian_log_prob(actions, mean, stddev_old) + gaussian_log_prob(actions, mean_old, stddev)))
    direct = direct.sum(0).mean()
    direct_grads = th.autograd.grad(direct, (mean, stddev))
    assert ours.item() == pytest.approx(direct.item(), rel=1e-12)
    for g, ref in zip(grads, direct_grads, strict=True):
        assert th.allclose(g, ref, rtol=1e-9, atol=1e-12)


def test_learned_epsilon_estep_gradient_matches_finite_differences():
    """The implicit-function gradient of the weights in the per-state bounds, checked numerically (float64).

    The weights' value uses the bisected temperature, so its numerical derivative is that of the
    exact root; 60 bisection steps make the root accurate far below the finite-difference step.
    """
    from mompo_sb3.losses import learned_epsilon_estep

    g = th.Generator().manual_seed(0)
    q = th.randn(2, 6, 3, generator=g, dtype=th.float64) * 2.0  # [L, N, B]
    eps = (th.rand(3, 2, generator=g, dtype=th.float64) * 0.8 + 0.2).requires_grad_(True)  # [B, L]
    project = th.randn(2, 6, 3, generator=g, dtype=th.float64)  # a generic scalar function of the weights

    def f(epsilons):
        return (learned_epsilon_estep(q, epsilons, iterations=60).weights * project).sum()

    assert th.autograd.gradcheck(f, (eps,), eps=1e-6, atol=1e-5, rtol=1e-4)


def brute_force_nonuniform(probs, reward, discount, atoms):
    """The L2 projection on any increasing support: each shifted atom splits its mass between
    its two neighbours by linear interpolation (a loop, no vectorisation)."""
    out = np.zeros_like(probs)
    for p, z in zip(probs, atoms, strict=True):
        target = min(max(reward + discount * z, atoms[0]), atoms[-1])
        j = max(k for k in range(len(atoms) - 1) if atoms[k] <= target)
        share = (target - atoms[j]) / (atoms[j + 1] - atoms[j])
        out[j] += p * (1 - share)
        out[j + 1] += p * share
    return out


@pytest.mark.parametrize("support", [(0.0, 200.0), (-1500.0, 0.0), (-50.0, 50.0)])
def test_nonuniform_projection_against_brute_force(support):
    from mompo_sb3.losses import make_atoms

    rng = np.random.default_rng(1)
    atoms = make_atoms(*support, 41, "symlog").double()
    assert bool((atoms[1:] > atoms[:-1]).all()) and atoms[0] == support[0] and atoms[-1] == support[1]
    gaps = (atoms[1:] - atoms[:-1]).numpy()
    assert gaps.min() < 0.05 * gaps.max()  # dense near 0, sparse far from it
    span = support[1] - support[0]
    for _ in range(30):
        probs = rng.dirichlet(np.ones(41))
        reward, discount = rng.uniform(-0.1, 0.1) * span, rng.choice([0.0, 0.99, 0.9**5, 1.0])
        ours = categorical_l2_project(th.tensor(probs), th.tensor(reward), th.tensor(discount), atoms, uniform=False).numpy()
        ref = brute_force_nonuniform(probs, reward, discount, atoms.numpy())
        np.testing.assert_allclose(ours, ref, atol=1e-12)
        clipped_mean = (probs * np.clip(reward + discount * atoms.numpy(), *support)).sum()
        assert (ours * atoms.numpy()).sum() == pytest.approx(clipped_mean, abs=1e-9 * span)
    # On an evenly spaced support the general path equals the O(A) uniform one.
    even = th.linspace(-10, 10, 21, dtype=th.float64)
    probs = th.tensor(rng.dirichlet(np.ones(21)))
    th.testing.assert_close(categorical_l2_project(probs, th.tensor(1.3), th.tensor(0.9), even, uniform=False),
                            categorical_l2_project(probs, th.tensor(1.3), th.tensor(0.9), even))  # fmt: skip


def test_make_atoms_refuses_unknown_spacing():
    from mompo_sb3.losses import make_atoms

    with pytest.raises(ValueError, match="'linear' or 'symlog', got 'log'"):
        make_atoms(0, 1, 11, "log")
