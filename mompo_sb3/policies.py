"""Networks of MO-MPO: a Gaussian policy, a categorical distributional critic, their targets and the duals.

Actions inside the policy and the critic are in normalised units: [-1, 1] maps to the action
space's bounds (SB3's convention for its replay buffer). ``predict`` returns env units.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, CombinedExtractor, FlattenExtractor, NatureCNN
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn
from torch.nn import functional as F

from mompo_sb3.losses import inverse_softplus_dual, inverse_softplus_dual_tensor, make_atoms, softplus_dual
from mompo_sb3.runtime import CompiledOrEager

DEFAULT_POLICY_ARCH = (256, 256, 256)
DEFAULT_CRITIC_ARCH = (512, 512, 256)


#: What ``MOMPOPolicy(critic_type=...)`` accepts.
CRITIC_TYPES = ("categorical", "scalar")


def check_critic_and_duals(v_min: float, v_max: float, n_atoms: int, init_temperature: float) -> None:
    """The critic support and the initial temperature, validated in one place (MOMPO and its policy)."""
    if not (v_min < v_max):
        raise ValueError(f"v_min must be < v_max, got v_min={v_min!r}, v_max={v_max!r}")
    if not (math.isfinite(v_min) and math.isfinite(v_max)):
        raise ValueError(f"v_min and v_max must be finite, got v_min={v_min!r}, v_max={v_max!r}")
    if int(n_atoms) != n_atoms or int(n_atoms) < 2:
        raise ValueError(f"n_atoms must be an integer >= 2, got {n_atoms!r}")
    if not (init_temperature > 0 and math.isfinite(init_temperature)):
        raise ValueError(f"init_temperature must be a finite number > 0, got {init_temperature!r}")


class _ReLUFromOutput(th.autograd.Function):
    """ReLU whose backward reads the sign of its saved output: ``grad * sign(relu(x))``, the same gradient as
    ``F.relu``'s (1 where x > 0, 0 elsewhere, 0 at x = 0 too) with a float saved for backward, never a bool mask."""

    @staticmethod
    def forward(x: th.Tensor) -> th.Tensor:
        return x.clamp_min(0.0)

    @staticmethod
    def setup_context(ctx: Any, inputs: tuple[th.Tensor], output: th.Tensor) -> None:
        ctx.save_for_backward(output)

    @staticmethod
    def backward(ctx: Any, grad: th.Tensor) -> th.Tensor:
        (output,) = ctx.saved_tensors
        return grad * output.sign()


def relu(x: th.Tensor) -> th.Tensor:
    """``F.relu``, and inside ``torch.compile`` a ReLU whose backward needs no bool mask.

    Why: where only the input's gradient is needed (the policy's pathwise loss through the critic), torch.compile's
    partitioner saves ReLU's mask ``x <= 0`` as a bool tensor, and Inductor's CPU kernels that store or load bool
    masks run ~40x slower than float ones (torch 2.13, AVX2: 2.5 ms for a 256 x 512 mask against 0.06 ms). With
    the mask's float source saved instead, the compiled update of the ``small-budget-simba-narrow`` preset is
    faster (``docs/benchmarks.md``); the values and gradients are ``F.relu``'s (tested), eager code is unchanged.
    """
    if th.compiler.is_compiling():
        return _ReLUFromOutput.apply(x)
    return F.relu(x)


class ReLU(nn.ReLU):
    """``nn.ReLU`` computed by :func:`relu` (the same values and gradients; no bool mask when compiled)."""

    def forward(self, input: th.Tensor) -> th.Tensor:
        return relu(input)


#: The MLP torsos of the actor and the (MLP) critic: the paper's, and SAC's.
TORSOS = ("layernorm", "relu")
#: The actor's output heads: MPO's (small-init mean, softplus stddev) and SAC's (clipped log-stddev).
ACTOR_HEADS = ("mpo", "sac")
SAC_LOG_STD_MIN, SAC_LOG_STD_MAX = -20.0, 2.0  # SB3's SAC actor clips its log-stddev to these


def layer_norm_mlp(input_dim: int, sizes: tuple[int, ...] | list[int], torso: str = "layernorm") -> nn.Sequential:
    """The torso of an MLP network.

    ``"layernorm"`` (the paper's): Linear -> LayerNorm -> tanh, then Linear -> ELU for each further
    size. ``"relu"`` (SB3 SAC's and TD3's): Linear -> ReLU for each size.
    """
    if torso not in TORSOS:
        raise ValueError(f"torso must be one of {TORSOS}, got {torso!r}")
    if not sizes:
        raise ValueError(
            "MOMPO's networks need at least one hidden layer (net_arch=[] is refused: the paper's first layer is "
            "Linear -> LayerNorm -> tanh); pass e.g. net_arch=[64]"
        )
    if torso == "relu":
        inputs = [input_dim, *sizes[:-1]]
        return nn.Sequential(*[m for prev, size in zip(inputs, sizes, strict=True) for m in (nn.Linear(prev, size), ReLU())])
    layers: list[nn.Module] = [nn.Linear(input_dim, sizes[0]), nn.LayerNorm(sizes[0]), nn.Tanh()]
    for prev, size in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Linear(prev, size), nn.ELU()]
    return nn.Sequential(*layers)


class ObservationNormalizer(nn.Module):
    """Running mean and variance of the observations, applied inside the policy and the critics.

    ``forward(obs) = clip((obs - mean) / sqrt(var + eps), -clip, clip)``. The statistics are
    buffers (saved in the model's ``policy.pth``, so a teacher file carries them) and change
    only through :meth:`update`, which MOMPO calls on each collected observation while
    learning: evaluation and ``predict`` never move them. Until the first update it is the
    identity (mean 0, var 1). Updates use Chan et al.'s parallel formula in float64.
    """

    mean: th.Tensor
    var: th.Tensor
    count: th.Tensor

    def __init__(self, shape: tuple[int, ...], clip: float = 10.0, eps: float = 1e-8) -> None:
        super().__init__()
        if not (clip > 0):
            raise ValueError(f"observation clip must be > 0, got {clip!r}")
        self.shape, self.clip, self.eps = tuple(int(v) for v in shape), float(clip), float(eps)
        self.register_buffer("mean", th.zeros(self.shape))
        self.register_buffer("var", th.ones(self.shape))
        self.register_buffer("count", th.zeros((), dtype=th.float64))
        self._mean64 = np.zeros(self.shape)
        self._var64 = np.ones(self.shape)

    @th.no_grad()
    def update(self, observations: np.ndarray) -> None:
        """Fold a batch of observations ``[n, *shape]`` (numpy, env units) into the statistics."""
        batch = np.asarray(observations, dtype=np.float64).reshape(-1, *self.shape)
        if not np.isfinite(batch).all():
            return  # a physics error's zeroed or a NaN observation must not poison the statistics
        n, count = batch.shape[0], float(self.count)
        if n == 0:
            return
        # The float64 mirror of the buffers is kept in step by this method and _load_from_state_dict.
        batch_mean, batch_var = batch.mean(axis=0), batch.var(axis=0)
        total = count + n
        delta = batch_mean - self._mean64
        self._mean64 = self._mean64 + delta * (n / total)
        self._var64 = (self._var64 * count + batch_var * n + delta**2 * (count * n / total)) / total
        self.mean.copy_(th.as_tensor(self._mean64, dtype=th.float32))  # in place: compiled callers see the same tensor
        self.var.copy_(th.as_tensor(self._var64, dtype=th.float32))
        self.count.fill_(total)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        return ((obs.float() - self.mean) * th.rsqrt(self.var + self.eps)).clamp(-self.clip, self.clip)

    def _load_from_state_dict(self, state_dict, prefix, local_metadata, strict, missing_keys, unexpected_keys, error_msgs):
        for name in ("mean", "var"):
            value = state_dict.get(prefix + name)
            if value is not None and tuple(value.shape) != self.shape:
                raise ValueError(
                    f"observation statistics {prefix + name!r} have shape {tuple(value.shape)}, but the observation "
                    f"space has shape {self.shape}: the saved model does not match this environment"
                )
        super()._load_from_state_dict(state_dict, prefix, local_metadata, strict, missing_keys, unexpected_keys, error_msgs)
        self._mean64 = self.mean.double().cpu().numpy()
        self._var64 = self.var.double().cpu().numpy()


class ResidualBlock(nn.Module):
    """SimBa's block: ``x + W2 relu(W1 LayerNorm(x))`` (inverted bottleneck, ``expansion`` x wider)."""

    def __init__(self, width: int, expansion: int = 4) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(width)
        self.up = nn.Linear(width, width * expansion)
        self.down = nn.Linear(width * expansion, width)
        self.act = ReLU()
        nn.init.kaiming_normal_(self.up.weight, nonlinearity="relu")
        nn.init.zeros_(self.up.bias)
        nn.init.xavier_uniform_(self.down.weight)
        nn.init.zeros_(self.down.bias)

    def forward(self, x: th.Tensor) -> th.Tensor:
        return x + self.down(self.act(self.up(self.norm(x))))


def init_logits(logits: nn.Linear, n_heads: int, n_atoms: int, initial_atom: int | None) -> None:
    """Near-zero weights; biases zero (a uniform start) or, with ``initial_atom``, 99.9% of each head's
    mass on that atom. On a support [0, v_max] a uniform start means Q = v_max / 2 everywhere, which
    n-step bootstrapping washes out only by gamma^n per target period (~16k updates at n = 5)."""
    nn.init.uniform_(logits.weight, -1e-3, 1e-3)
    nn.init.zeros_(logits.bias)
    if initial_atom is not None:
        with th.no_grad():
            logits.bias.view(n_heads, n_atoms)[:, initial_atom] = math.log(999.0 * (n_atoms - 1))


class EncodedCritic(nn.Module):
    """A categorical critic that encodes the state once and conditions a small head on each action.

    ``z = LayerNorm(blocks(Linear(features)))`` (SimBa: residual LayerNorm blocks), then per
    action ``logits = head(concat(z, clip(a, -1, 1)))`` with head Linear -> LayerNorm -> ELU,
    (Linear -> ELU)*, Linear. :meth:`forward_samples` evaluates N actions per state with one
    encoder pass per state (and the head's first layer split into its state part, computed
    once, and its action part): the E-step's and the bootstrap's B x N pairs cost a head each,
    not a whole critic each. ``initial_atom``: the atom that holds 99.9% of the initial mass
    (the policy passes the one nearest 0, so that Q starts near 0 on any support).
    """

    optimizer: th.optim.Optimizer  # set by MOMPOPolicy._build

    def __init__(self, features_dim: int, action_dim: int, head_arch, n_heads: int, n_atoms: int,
                 width: int = 256, blocks: int = 2, expansion: int = 4,
                 initial_atom: int | None = None, action_input: str = "head") -> None:  # fmt: skip
        super().__init__()
        if not head_arch:
            raise ValueError("the critic head needs at least one hidden layer (net_arch['qf'])")
        if blocks < 0 or width < 1:
            raise ValueError(f"critic_encoder needs width >= 1 and blocks >= 0, got {width!r}, {blocks!r}")
        if action_input not in ("head", "encoder"):
            raise ValueError(f"critic_encoder's action_input must be 'head' or 'encoder', got {action_input!r}")
        self.n_heads, self.n_atoms, self.features_dim = n_heads, n_atoms, features_dim
        self.action_input = action_input
        # "encoder" (SimBa's critic): the action joins the state at the encoder's input, so every block sees it.
        self.embed = nn.Linear(features_dim + (action_dim if action_input == "encoder" else 0), width)
        nn.init.orthogonal_(self.embed.weight)
        nn.init.zeros_(self.embed.bias)
        self.blocks = nn.Sequential(*[ResidualBlock(width, expansion) for _ in range(blocks)])
        self.encoder_norm = nn.LayerNorm(width)
        self.head_state = nn.Linear(width, head_arch[0])
        self.head_action = nn.Linear(action_dim, head_arch[0], bias=False) if action_input == "head" else None
        self.head_norm = nn.LayerNorm(head_arch[0])
        layers: list[nn.Module] = []
        for prev, size in zip(head_arch[:-1], head_arch[1:], strict=True):
            layers += [nn.Linear(prev, size), nn.ELU()]
        self.head_torso = nn.Sequential(*layers)
        self.logits = nn.Linear(head_arch[-1], n_heads * n_atoms)
        init_logits(self.logits, n_heads, n_atoms, initial_atom)

    def encode(self, features: th.Tensor) -> th.Tensor:  # [..., F] -> [..., W]
        return self.encoder_norm(self.blocks(self.embed(features)))

    def head(self, state_part: th.Tensor, actions: th.Tensor | None) -> th.Tensor:
        """state_part = head_state(z) broadcastable against the action part (none with ``action_input="encoder"``,
        where z has seen the action) -> logits [..., R, A]."""
        if self.head_action is not None and actions is not None:
            state_part = state_part + self.head_action(actions.clamp(-1.0, 1.0))
        hidden = F.elu(self.head_norm(state_part))
        out = self.logits(self.head_torso(hidden))
        return out.view(*out.shape[:-1], self.n_heads, self.n_atoms)

    def forward(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:  # [..., F], [..., D] -> [..., R, A]
        if self.action_input == "encoder":
            if features.dim() < actions.dim():  # [B, F] against [N, B, D]
                features = features.expand(*actions.shape[:-1], features.shape[-1])
            joint = th.cat([features, actions.clamp(-1.0, 1.0)], dim=-1)
            return self.head(self.head_state(self.encode(joint)), None)
        return self.head(self.head_state(self.encode(features)), actions)

    def forward_samples(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """features [B, F], actions [N, B, D] -> logits [N, B, R, A]: ``forward`` itself. With the action at the
        head (default) the state part [B, W] broadcasts over the N actions, so each state is encoded once; with
        ``action_input="encoder"`` each of the B x N pairs runs the whole critic."""
        return self(features, actions)


class EpsilonHead(nn.Module):
    """The paper's bottleneck (32, 16, ReLU) from the policy encoder to per-state teacher bounds.

    Output ``epsilon_i(o) = epsilon_max * (tanh(x_i) + 1) / 2`` in [0, epsilon_max].
    """

    def __init__(self, hidden_dim: int, n_outputs: int, epsilon_max: float) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(hidden_dim, 32), ReLU(), nn.Linear(32, 16), ReLU(), nn.Linear(16, n_outputs))
        last = self.net[-1]
        assert isinstance(last, nn.Linear)
        nn.init.zeros_(last.weight)
        nn.init.zeros_(last.bias)  # start at epsilon_max / 2
        self.epsilon_max = float(epsilon_max)

    def forward(self, hidden: th.Tensor) -> th.Tensor:  # [B, n_outputs]
        return self.epsilon_max * 0.5 * (th.tanh(self.net(hidden)) + 1.0)


class GaussianActor(nn.Module):
    """Diagonal Gaussian over the torso's output (``torso``, :func:`layer_norm_mlp`).

    ``heads="mpo"`` (the paper's): mean (small init) and stddev = sp(x) * init_std / sp(0) + min_std.
    ``heads="sac"`` (SB3 SAC's): both heads with PyTorch's default init, stddev = exp(clip(x, -20, 2))
    (``init_std`` and ``min_std`` unused). With ``n_epsilons > 0`` it also carries an
    :class:`EpsilonHead` (agent-chosen teacher bounds).
    """

    optimizer: th.optim.Optimizer  # set by MOMPOPolicy._build

    def __init__(self, features_dim: int, action_dim: int, net_arch, init_std: float, min_std: float,
                 n_epsilons: int = 0, epsilon_max: float = 1.0, torso: str = "layernorm",
                 heads: str = "mpo") -> None:  # fmt: skip
        super().__init__()
        if heads not in ACTOR_HEADS:
            raise ValueError(f"actor_heads must be one of {ACTOR_HEADS}, got {heads!r}")
        self.heads = heads
        self.encoder = layer_norm_mlp(features_dim, net_arch, torso)
        self.mean_head = nn.Linear(net_arch[-1], action_dim)
        self.stddev_head = nn.Linear(net_arch[-1], action_dim)
        if heads == "mpo":
            for head in (self.mean_head, self.stddev_head):
                nn.init.uniform_(head.weight, -1e-4, 1e-4)
                nn.init.zeros_(head.bias)
        self.init_std, self.min_std = init_std, min_std
        self._std_scale = init_std / F.softplus(th.zeros(())).item()
        self.epsilon_head = EpsilonHead(net_arch[-1], n_epsilons, epsilon_max) if n_epsilons else None

    def forward_with_hidden(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        hidden = self.encoder(features)  # [B, W]
        if self.heads == "sac":
            stddev = self.stddev_head(hidden).clamp(SAC_LOG_STD_MIN, SAC_LOG_STD_MAX).exp()
        else:
            stddev = F.softplus(self.stddev_head(hidden)) * self._std_scale + self.min_std
        return self.mean_head(hidden), stddev, hidden

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:  # ([B, D], [B, D])
        mean, stddev, _ = self.forward_with_hidden(features)
        return mean, stddev


class DistributionalCritic(nn.Module):
    """Categorical critic with one head per reward objective, all in one network pass.

    Input concat(features, clip(action, -1, 1)); output logits [..., R, A] (R reward heads, A atoms).
    ``initial_atom``: as :class:`EncodedCritic`'s (None: the paper's uniform start).
    """

    optimizer: th.optim.Optimizer  # set by MOMPOPolicy._build

    def __init__(self, features_dim: int, action_dim: int, net_arch, n_heads: int, n_atoms: int,
                 initial_atom: int | None = None, torso: str = "layernorm") -> None:  # fmt: skip
        super().__init__()
        self.n_heads, self.n_atoms, self.features_dim = n_heads, n_atoms, features_dim
        self.torso = layer_norm_mlp(features_dim + action_dim, net_arch, torso)
        self.logits = nn.Linear(net_arch[-1], n_heads * n_atoms)
        init_logits(self.logits, n_heads, n_atoms, initial_atom)

    def forward(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        hidden = self.torso(th.cat([features, actions.clamp(-1.0, 1.0)], dim=-1))
        return self.logits(hidden).view(*features.shape[:-1], self.n_heads, self.n_atoms)

    def forward_samples(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """features [B, F], actions [N, B, D] -> logits [N, B, R, A] (the torso runs on all B x N pairs)."""
        return self(features.expand(actions.shape[0], *features.shape), actions)


class CriticEnsemble(nn.Module):
    """``n`` independent critics (own weights, own initialisation) evaluated as one.

    Outputs are the members' logits side by side, ``[..., n * R, A]`` (member-major), so code that
    treats the critic's heads alike (the cross-entropy, the bf16 autocast evaluation) needs no
    change; :func:`mompo_sb3.update.target_distributions` takes, per sample and objective, the
    member with the lowest Q (the clipped double Q of TD3 and SAC), and the pathwise step the
    lowest member Q.
    """

    optimizer: th.optim.Optimizer  # set by MOMPOPolicy._build

    def __init__(self, members: Sequence[DistributionalCritic | EncodedCritic]) -> None:
        super().__init__()
        self.members: Sequence[DistributionalCritic | EncodedCritic] = nn.ModuleList(members)  # type: ignore[assignment]
        first = members[0]
        self.n_members = len(members)
        self.n_heads = self.n_members * int(first.n_heads)
        self.n_atoms, self.features_dim = int(first.n_atoms), int(first.features_dim)

    def forward(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:  # -> [..., n * R, A]
        return th.cat([member(features, actions) for member in self.members], dim=-2)

    def forward_samples(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:  # -> [N, B, n * R, A]
        return th.cat([member.forward_samples(features, actions) for member in self.members], dim=-2)


def _mixed_precision_forward(
    features: th.Tensor,  # [B, F] fp32, one row per state
    actions: th.Tensor,  # [N, B, D] fp32, N sampled actions per state
    weights: list[tuple[th.Tensor, th.Tensor]],  # (W^T low precision, b fp32): features part, action part, then layers
    norm_weight: th.Tensor,
    norm_bias: th.Tensor,
    norm_eps: float,
) -> th.Tensor:  # [N * B, R * A] fp32
    """The critic's forward over N actions per state, low-precision matrix products, fp32 activations.

    The first layer is split: its features part is computed once per state and broadcast over
    the N actions. On CPUs, bf16 matrix products are fast (AMX) but bf16 tanh/ELU are not;
    computing the activations in fp32 between bf16 products, fused by torch.compile, keeps both fast.
    """
    (w_features, bias), (w_actions, _) = weights[0], weights[1]
    dtype = w_features.dtype
    n_samples, batch = actions.shape[0], actions.shape[1]
    per_state = (features.to(dtype) @ w_features).float() + bias  # [B, H1]
    per_action = (actions.clamp(-1.0, 1.0).reshape(n_samples * batch, -1).to(dtype) @ w_actions).float()
    hidden = (per_action.view(n_samples, batch, -1) + per_state).view(n_samples * batch, -1)  # [N*B, H1]
    # LayerNorm from the first two moments, one pass over the row instead of two (fused by
    # torch.compile); the pre-activations are O(1), so E[x^2] - E[x]^2 loses nothing in fp32.
    mean = hidden.mean(dim=-1, keepdim=True)
    variance = (hidden * hidden).mean(dim=-1, keepdim=True) - mean * mean
    normalised = (hidden - mean) * th.rsqrt(variance.clamp_min(0.0) + norm_eps) * norm_weight + norm_bias
    hidden = 2.0 * th.sigmoid(2.0 * normalised) - 1.0  # = tanh; inductor's CPU tanh is several times slower
    for weight, layer_bias in weights[2:-1]:
        hidden = F.elu((hidden.to(dtype) @ weight).float() + layer_bias)
    weight, layer_bias = weights[-1]
    return (hidden.to(dtype) @ weight).float() + layer_bias


class LowPrecisionCritic:
    """A bf16 snapshot of a (target) critic for fast no-grad evaluation of N actions per state.

    Refreshed with :meth:`refresh` whenever the source critic changes (hard target updates
    change it once per ``target_update_period`` updates, so the cast is amortised).
    Optionally compiled with ``torch.compile`` (falls back to eager if compilation fails).
    """

    def __init__(self, critic: DistributionalCritic, dtype: th.dtype = th.bfloat16, compile: bool = False) -> None:
        self.critic, self.dtype = critic, dtype
        self.weights: list[tuple[th.Tensor, th.Tensor]] = []
        self._forward = (
            CompiledOrEager(_mixed_precision_forward, "the bf16 target critic") if compile else _mixed_precision_forward
        )
        self.refresh()

    def refresh(self) -> None:
        """Re-cast the source critic's weights, in place (the tensors keep their identity, so a
        compiled caller sees the same inputs and is not recompiled)."""
        linears = [m for m in self.critic.torso if isinstance(m, nn.Linear)] + [self.critic.logits]
        first = linears[0].weight.detach()  # [H1, F + D]
        action_dim = first.shape[1] - self.critic.features_dim
        transposed = first.t().contiguous()
        weights = [
            (transposed[:-action_dim].to(self.dtype).contiguous(), linears[0].bias.detach().float().clone()),
            (transposed[-action_dim:].to(self.dtype).contiguous(), linears[0].bias.detach().float().clone()),
        ]
        weights += [(m.weight.detach().t().contiguous().to(self.dtype), m.bias.detach().float().clone())
                    for m in linears[1:]]  # fmt: skip
        if not self.weights:
            self.weights = weights
        for current, fresh in zip(self.weights, weights, strict=True):
            for old, new in zip(current, fresh, strict=True):
                old.copy_(new)
        norm = self.critic.torso[1]
        assert isinstance(norm, nn.LayerNorm)
        self.norm: nn.LayerNorm = norm

    def __call__(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """features [B, F], actions [N, B, D] -> logits [N, B, R, A]."""
        out = self._forward(features, actions, self.weights, self.norm.weight, self.norm.bias, self.norm.eps)
        return out.view(actions.shape[0], actions.shape[1], self.critic.n_heads, self.critic.n_atoms)


class AutocastCritic:
    """Low-precision evaluation of an :class:`EncodedCritic`, a :class:`CriticEnsemble` or an MLP critic whose torso is not
    the paper's (``torso="relu"``) over N actions per state: its
    ``forward_samples`` under bf16 autocast (optionally compiled). The same interface as
    :class:`LowPrecisionCritic`; it reads the critic's own weights, so :meth:`refresh` has nothing to do."""

    def __init__(self, critic: DistributionalCritic | EncodedCritic | CriticEnsemble, dtype: th.dtype = th.bfloat16,
                 compile: bool = False) -> None:  # fmt: skip
        self.critic, self.dtype = critic, dtype
        self._forward = (
            CompiledOrEager(self._autocast_forward, "the bf16 target critic") if compile else self._autocast_forward
        )

    def _autocast_forward(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        with th.autocast(features.device.type, dtype=self.dtype):
            logits = self.critic.forward_samples(features, actions)
        return logits.float()

    def refresh(self) -> None:
        """Nothing to re-cast: autocast casts the current weights at each call."""

    def __call__(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """features [B, F], actions [N, B, D] -> logits [N, B, R, A]."""
        return self._forward(features, actions)


def low_precision_critic(critic: DistributionalCritic | EncodedCritic | CriticEnsemble, torso: str,
                         dtype: th.dtype = th.bfloat16, compile: bool = False) -> LowPrecisionCritic | AutocastCritic:  # fmt: skip
    """The low-precision evaluation of ``critic`` over N actions per state that ``MOMPO(bf16="target")`` uses: the
    fused :class:`LowPrecisionCritic` for an MLP critic with the paper's LayerNorm torso (``torso="layernorm"``),
    :class:`AutocastCritic` for the others (encoded critics, ensembles, ReLU torsos)."""
    if isinstance(critic, (EncodedCritic, CriticEnsemble)) or torso != "layernorm":
        return AutocastCritic(critic, dtype, compile=compile)
    return LowPrecisionCritic(critic, dtype, compile=compile)


class Duals(nn.Module):
    """The Lagrange multipliers: one temperature per objective and the M-step alphas.

    Stored as unconstrained parameters p (value = softplus(p) + 1e-8), floored at -18.
    """

    def __init__(self, n_objectives: int, action_dim: int, init_temperature: float, init_alpha_mean: float,
                 init_alpha_stddev: float, per_dim_constraining: bool) -> None:  # fmt: skip
        super().__init__()
        n_alpha = action_dim if per_dim_constraining else 1
        self.temperature_parameter = nn.Parameter(th.full((n_objectives,), inverse_softplus_dual(init_temperature)))
        self.alpha_mean_parameter = nn.Parameter(th.full((n_alpha,), inverse_softplus_dual(init_alpha_mean)))
        self.alpha_stddev_parameter = nn.Parameter(th.full((n_alpha,), inverse_softplus_dual(init_alpha_stddev)))

    def temperatures(self) -> th.Tensor:  # [K]
        return softplus_dual(self.temperature_parameter)

    def alphas(self) -> tuple[th.Tensor, th.Tensor]:
        return softplus_dual(self.alpha_mean_parameter), softplus_dual(self.alpha_stddev_parameter)


class MOMPOPolicy(BasePolicy):
    """Policy, critic, their hard-copied targets and the duals of MO-MPO.

    :param net_arch: ``dict(pi=[...], qf=[...])`` or one list for both. Default: the paper's
        policy (256, 256, 256) and critic (512, 512, 256). Each needs at least one layer (SB3's
        ``net_arch=[]``, linear networks, is refused: the first layer is Linear -> LayerNorm -> tanh).
    :param n_reward_heads: critic heads (one per reward objective); set by ``MOMPO``.
    :param n_objectives: number of temperatures; set by ``MOMPO``.
    :param n_atoms, v_min, v_max: categorical support of the critic.
    :param init_std: the policy's initial stddev (normalised units); ``min_std`` its floor.
    :param init_temperature, init_alpha_mean, init_alpha_stddev: initial dual values.
    :param per_dim_constraining: one alpha per action dimension (acme's default) or one in all.
    :param dual_learning_rate: Adam learning rate of the duals (paper: 1e-2).
    :param normalize_observations: normalise observations with running statistics
        (:class:`ObservationNormalizer`, shared by the actor, the critic and their targets,
        saved in the model; Box observations only). ``obs_clip`` bounds the normalised values.
    :param atom_spacing: ``"linear"`` (default, the paper's) or ``"symlog"``: atoms dense near 0 and
        a constant ratio apart far from it (:func:`mompo_sb3.losses.make_atoms`, ``atom_scale`` the
        value below which they are about linear), to resolve small returns. With symlog atoms either
        critic starts with 99.9% of its mass on the atom nearest 0 (Q ~ 0), not uniform.
    :param critic_encoder: ``None`` (default): the paper's critic, an MLP over (state, action).
        A dict ``{"width": 256, "blocks": 2, "expansion": 4}``: an :class:`EncodedCritic`, whose
        state encoder (residual LayerNorm blocks) runs once per state and whose head
        (``net_arch["qf"]``) runs once per action. With ``"action_input": "encoder"`` (default
        ``"head"``) the action joins the state at the encoder's input, as SimBa's critic: every block sees
        it, and each sampled action runs the whole critic (the cheap-over-N form is lost).
    :param n_critics: 1 (default, the paper's) or more independent critics (a
        :class:`CriticEnsemble`), each trained on the same target; the target and the E-step use,
        per sample, the lowest member Q (clipped double Q, as SAC and TD3 against over-estimation),
        and so does the pathwise step. Each member costs a whole critic.
    :param critic_type: ``"categorical"`` (default, the paper's): a distribution over ``n_atoms``
        atoms per reward objective, learned by cross-entropy against the projected target.
        ``"scalar"``: one output per reward objective, Q itself, learned by squared error against
        the n-step target (as SAC's and TD3's critics); ``n_atoms``, ``v_min``, ``v_max`` then go unused.
    :param squash_actions: ``False`` (default, the paper's): actions are the Gaussian's samples,
        clipped to the bounds by the env and the critic. ``True``: actions are ``tanh`` of them (as
        SAC's), so a mean past a bound still gives distinct actions. The Gaussian, its trust regions
        and the M-step's likelihood live before the tanh (a KL is the same on either side of it);
        the critic and the value objectives see the squashed actions; a teacher loaded from such a
        model applies the tanh correction as for SAC.
    :param torso: ``"layernorm"`` (default, the paper's): the actor's and the MLP critic's torso is
        Linear -> LayerNorm -> tanh, then Linear -> ELU. ``"relu"``: Linear -> ReLU throughout (SB3
        SAC's and TD3's MLPs). The encoded critic (``critic_encoder``) keeps its own form.
    :param actor_heads: ``"mpo"`` (default, the paper's): a small-init mean head and a softplus
        stddev starting at ``init_std``. ``"sac"``: SB3 SAC's heads, PyTorch's default init and
        stddev = exp(log-stddev clipped to [-20, 2]); ``init_std`` and ``min_std`` then go unused.
    :param init_entropy_coef: ``None`` (default): no entropy term. A value > 0: the coefficient
        alpha of the pathwise step's entropy bonus (set by ``SACWithTeachers(ent_coef=...)``), kept as
        ``log_entropy_coef``; learned (``learn_entropy_coef``, SAC's rule, at the policy's
        learning rate, in its own group of ``dual_optimizer``) or fixed.
    """

    actor_features_extractor: BaseFeaturesExtractor
    critic_features_extractor: BaseFeaturesExtractor
    actor: GaussianActor
    actor_target: GaussianActor
    critic: DistributionalCritic | EncodedCritic | CriticEnsemble
    critic_target: DistributionalCritic | EncodedCritic | CriticEnsemble
    obs_normalizer: ObservationNormalizer | None
    duals: Duals
    dual_optimizer: th.optim.Optimizer
    atoms: th.Tensor
    action_low: th.Tensor
    action_high: th.Tensor

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        n_reward_heads: int = 1,
        n_objectives: int = 2,
        n_atoms: int = 51,
        v_min: float = -150.0,
        v_max: float = 150.0,
        init_std: float = 0.5,
        min_std: float = 1e-6,
        init_temperature: float = 10.0,
        init_alpha_mean: float = 1.0,
        init_alpha_stddev: float = 10.0,
        per_dim_constraining: bool = True,
        dual_learning_rate: float = 1e-2,
        n_learned_epsilons: int = 0,
        epsilon_max: float = 1.0,
        normalize_observations: bool = False,
        obs_clip: float = 10.0,
        atom_spacing: str = "linear",
        atom_scale: float = 0.01,
        critic_encoder: dict[str, Any] | None = None,
        squash_actions: bool = False,
        n_critics: int = 1,
        critic_type: str = "categorical",
        torso: str = "layernorm",
        actor_heads: str = "mpo",
        init_entropy_coef: float | None = None,
        learn_entropy_coef: bool = False,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        use_sde: bool = False,
    ) -> None:
        if use_sde:
            raise ValueError("MOMPO does not support gSDE (use_sde=True)")
        optimizer_kwargs = dict(optimizer_kwargs or {})
        if optimizer_class is th.optim.Adam and not {"fused", "foreach"} & set(optimizer_kwargs):
            optimizer_kwargs["fused"] = True  # one kernel for all parameters: ~3x faster steps on CPU
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class,
            features_extractor_kwargs,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            normalize_images=normalize_images,
            squash_output=False,
        )
        if not isinstance(action_space, spaces.Box):
            raise TypeError(f"MOMPO needs a Box action space, got {action_space}")
        check_critic_and_duals(v_min, v_max, n_atoms, init_temperature)
        if not (init_std > 0 and min_std >= 0):
            raise ValueError(f"init_std must be > 0 and min_std >= 0, got {init_std!r}, {min_std!r}")
        if net_arch is None:
            pi_arch, qf_arch = list(DEFAULT_POLICY_ARCH), list(DEFAULT_CRITIC_ARCH)
        elif isinstance(net_arch, dict):
            pi_arch, qf_arch = list(net_arch["pi"]), list(net_arch["qf"])
        else:
            pi_arch = qf_arch = list(net_arch)
        self.net_arch = {"pi": pi_arch, "qf": qf_arch}
        self.n_reward_heads, self.n_objectives, self.n_atoms = int(n_reward_heads), int(n_objectives), int(n_atoms)
        self.v_min, self.v_max = float(v_min), float(v_max)
        self.init_std, self.min_std = float(init_std), float(min_std)
        self.dual_kwargs: dict[str, Any] = dict(
            init_temperature=float(init_temperature),
            init_alpha_mean=float(init_alpha_mean),
            init_alpha_stddev=float(init_alpha_stddev),
            per_dim_constraining=bool(per_dim_constraining),
        )
        self.dual_learning_rate = float(dual_learning_rate)
        self.n_learned_epsilons, self.epsilon_max = int(n_learned_epsilons), float(epsilon_max)
        self.normalize_observations, self.obs_clip = bool(normalize_observations), float(obs_clip)
        if self.normalize_observations and not isinstance(observation_space, spaces.Box):
            raise ValueError(f"normalize_observations needs a Box observation space, got {type(observation_space).__name__}")
        allowed_encoder = {"width", "blocks", "expansion", "action_input"}
        if critic_encoder is not None and (not isinstance(critic_encoder, dict) or set(critic_encoder) - allowed_encoder):
            raise ValueError(
                f"critic_encoder must be None or a dict with keys {sorted(allowed_encoder)}, got {critic_encoder!r}"
            )
        self.critic_encoder = dict(critic_encoder) if critic_encoder is not None else None
        if not isinstance(squash_actions, (bool, np.bool_)):
            raise ValueError(f"squash_actions must be True or False, got {squash_actions!r}")
        self.squash_actions = bool(squash_actions)
        if isinstance(n_critics, bool) or not isinstance(n_critics, (int, np.integer)) or not 1 <= n_critics <= 10:
            raise ValueError(f"n_critics must be an integer from 1 to 10, got {n_critics!r}")
        self.n_critics = int(n_critics)
        if critic_type not in CRITIC_TYPES:
            raise ValueError(f"critic_type must be one of {CRITIC_TYPES}, got {critic_type!r}")
        self.critic_type = str(critic_type)
        if torso not in TORSOS:
            raise ValueError(f"torso must be one of {TORSOS}, got {torso!r}")
        if actor_heads not in ACTOR_HEADS:
            raise ValueError(f"actor_heads must be one of {ACTOR_HEADS}, got {actor_heads!r}")
        self.torso, self.actor_heads = str(torso), str(actor_heads)
        if init_entropy_coef is not None and not (init_entropy_coef > 0 and math.isfinite(init_entropy_coef)):
            raise ValueError(f"init_entropy_coef must be None or a finite number > 0, got {init_entropy_coef!r}")
        self.init_entropy_coef = None if init_entropy_coef is None else float(init_entropy_coef)
        self.learn_entropy_coef = bool(learn_entropy_coef) and self.init_entropy_coef is not None
        self.atom_spacing, self.atom_scale = str(atom_spacing), float(atom_scale)
        self.register_buffer(
            "atoms", make_atoms(self.v_min, self.v_max, self.n_atoms, self.atom_spacing, self.atom_scale), persistent=False
        )
        # Flattened, as SB3's replay buffers store actions: a Box of shape (2, 2) is 4 action dimensions.
        low = th.as_tensor(action_space.low, dtype=th.float32).reshape(-1)
        high = th.as_tensor(action_space.high, dtype=th.float32).reshape(-1)
        self.register_buffer("action_low", low, persistent=False)
        self.register_buffer("action_high", high, persistent=False)
        self._build(lr_schedule)

    def _build(self, lr_schedule: Schedule) -> None:
        action_dim = int(np.prod(self.action_space.shape or (1,)))
        self.actor_features_extractor = self.make_features_extractor()
        self.critic_features_extractor = self.make_features_extractor()
        features_dim = self.actor_features_extractor.features_dim
        self.actor = GaussianActor(features_dim, action_dim, self.net_arch["pi"], self.init_std, self.min_std,
                                   self.n_learned_epsilons, self.epsilon_max, self.torso, self.actor_heads)  # fmt: skip
        self.obs_normalizer = (
            ObservationNormalizer(tuple(self.observation_space.shape or ()), clip=self.obs_clip)
            if self.normalize_observations
            else None
        )
        critics = [self._make_critic(features_dim, action_dim) for _ in range(self.n_critics)]
        self.critic = critics[0] if self.n_critics == 1 else CriticEnsemble(critics)
        self.duals = Duals(self.n_objectives, action_dim, **self.dual_kwargs)
        # Targets: hard copies, never trained directly.
        self.actor_features_extractor_target = copy.deepcopy(self.actor_features_extractor)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_features_extractor_target = copy.deepcopy(self.critic_features_extractor)
        self.critic_target = copy.deepcopy(self.critic)
        for module in self.target_modules():
            module.requires_grad_(False)
            module.train(False)
        actor_params = list(self.actor_features_extractor.parameters()) + list(self.actor.parameters())
        critic_params = list(self.critic_features_extractor.parameters()) + list(self.critic.parameters())
        self.actor.optimizer = self.optimizer_class(actor_params, lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]
        self.critic.optimizer = self.optimizer_class(critic_params, lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]
        dual_groups: list[dict[str, Any]] = [{"params": list(self.duals.parameters())}]
        self.log_entropy_coef: nn.Parameter | None = None
        if self.init_entropy_coef is not None:
            self.log_entropy_coef = nn.Parameter(
                th.tensor(math.log(self.init_entropy_coef)), requires_grad=self.learn_entropy_coef
            )
            if self.learn_entropy_coef:  # SAC's: the entropy coefficient learns at the policy's rate
                dual_groups.append({"params": [self.log_entropy_coef], "lr": lr_schedule(1)})
        self.dual_optimizer = th.optim.Adam(dual_groups, lr=self.dual_learning_rate, fused=True)

    @property
    def scalar_critic(self) -> bool:
        return self.critic_type == "scalar"

    @th.no_grad()
    def rescale_values(self, head_factors: th.Tensor, temperature_factors: th.Tensor) -> None:
        """Multiply each reward head's values by its factor ([R], > 0), in the online and the target critics
        (their output layers: exact for a scalar critic), the temperatures by ``temperature_factors`` ([K]) and
        the entropy coefficient by the task head's factor: a change of the rewards' units
        (``MOMPO(reward_scale="auto")``) that leaves every value the same in reward units. Optimiser states
        are kept (Adam's steps are invariant to a gradient's scale)."""
        if not self.scalar_critic:
            raise ValueError(
                f"only a scalar critic's values rescale exactly, this policy's critic_type is {self.critic_type!r}"
            )
        if head_factors.shape != (self.n_reward_heads,) or temperature_factors.shape != (self.n_objectives,):
            raise ValueError(f"rescale_values needs [{self.n_reward_heads}] head and [{self.n_objectives}] temperature "
                             f"factors, got {tuple(head_factors.shape)} and {tuple(temperature_factors.shape)}")  # fmt: skip
        if not (bool((head_factors > 0).all()) and bool((temperature_factors > 0).all())):
            raise ValueError(
                f"rescale_values' factors must be > 0, got {head_factors.tolist()}, {temperature_factors.tolist()}"
            )
        for critic in (self.critic, self.critic_target):
            for member in critic.members if isinstance(critic, CriticEnsemble) else [critic]:
                logits = member.logits
                logits.weight.view(member.n_heads, member.n_atoms, -1).mul_(head_factors.view(-1, 1, 1))
                logits.bias.view(member.n_heads, member.n_atoms).mul_(head_factors.view(-1, 1))
        parameter = self.duals.temperature_parameter
        rescaled = inverse_softplus_dual_tensor(softplus_dual(parameter) * temperature_factors)
        parameter.copy_(th.where(temperature_factors == 1, parameter, rescaled))
        if self.log_entropy_coef is not None:
            self.log_entropy_coef.add_(th.log(head_factors[0]))

    def critic_values(self, output: th.Tensor) -> th.Tensor:
        """The critic's Q from its output ``[..., H, A]``: the mean over the atoms (categorical), or
        the single output itself (``critic_type="scalar"``, where A = 1). Returns [..., H] in fp32."""
        if self.scalar_critic:
            return output[..., 0].float()
        return th.softmax(output.float(), dim=-1) @ self.atoms

    def lowest_q(self, output: th.Tensor, head: int = 0) -> th.Tensor:
        """The lowest member's Q of one reward head from the critic's output ``[B, C * R, A]`` -> [B] (fp32)."""
        output = output.view(output.shape[0], self.n_critics, -1, output.shape[-1])  # [B, C, R, A]
        return self.critic_values(output[:, :, head : head + 1])[..., 0].min(dim=1).values

    def _make_critic(self, features_dim: int, action_dim: int) -> DistributionalCritic | EncodedCritic:
        if self.scalar_critic:  # one output per head, Q itself, starting near 0
            n_outputs, initial = 1, None
        elif self.critic_encoder is None and self.atom_spacing != "symlog":
            n_outputs, initial = self.n_atoms, None  # the paper's uniform start
        else:  # symlog atoms (not the paper's) or the encoded critic: the mass starts on the atom nearest 0
            n_outputs, initial = self.n_atoms, int(self.atoms.abs().argmin())
        if self.critic_encoder is None:
            return DistributionalCritic(features_dim, action_dim, self.net_arch["qf"], self.n_reward_heads, n_outputs,
                                        initial_atom=initial, torso=self.torso)  # fmt: skip
        encoder = self.critic_encoder
        return EncodedCritic(features_dim, action_dim, self.net_arch["qf"], self.n_reward_heads, n_outputs,
                             width=int(encoder.get("width", 256)), blocks=int(encoder.get("blocks", 2)),
                             expansion=int(encoder.get("expansion", 4)), initial_atom=initial,
                             action_input=encoder.get("action_input", "head"))  # fmt: skip

    # ---------------------------------------------------------------- structure
    def online_target_pairs(self) -> list[tuple[nn.Module, nn.Module]]:
        return [
            (self.actor_features_extractor, self.actor_features_extractor_target),
            (self.actor, self.actor_target),
            (self.critic_features_extractor, self.critic_features_extractor_target),
            (self.critic, self.critic_target),
        ]

    def target_modules(self) -> list[nn.Module]:
        return [target for _, target in self.online_target_pairs()]

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            net_arch=self.net_arch,
            n_reward_heads=self.n_reward_heads,
            n_objectives=self.n_objectives,
            n_atoms=self.n_atoms,
            v_min=self.v_min,
            v_max=self.v_max,
            init_std=self.init_std,
            min_std=self.min_std,
            dual_learning_rate=self.dual_learning_rate,
            n_learned_epsilons=self.n_learned_epsilons,
            epsilon_max=self.epsilon_max,
            normalize_observations=self.normalize_observations,
            obs_clip=self.obs_clip,
            atom_spacing=self.atom_spacing,
            atom_scale=self.atom_scale,
            critic_encoder=self.critic_encoder,
            squash_actions=self.squash_actions,
            n_critics=self.n_critics,
            critic_type=self.critic_type,
            torso=self.torso,
            actor_heads=self.actor_heads,
            init_entropy_coef=self.init_entropy_coef,
            learn_entropy_coef=self.learn_entropy_coef,
            features_extractor_class=self.features_extractor_class,
            features_extractor_kwargs=self.features_extractor_kwargs,
            lr_schedule=self._dummy_schedule,  # as SAC's policy: not needed to load the policy alone
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
            normalize_images=self.normalize_images,
            **self.dual_kwargs,
        )
        return data

    def set_training_mode(self, mode: bool) -> None:
        online = (self.actor_features_extractor, self.actor, self.critic_features_extractor, self.critic)
        # SB3 calls this before every predict (each env step): walking every submodule costs
        # ~60 us, so skip it when the online networks are already in that mode.
        if self.training == mode and all(module.training == mode for module in online):
            return
        for module in online:
            module.train(mode)
        self.training = mode

    def extract_features(self, obs: PyTorchObs, features_extractor: BaseFeaturesExtractor) -> th.Tensor:
        """SB3's preprocessing and features extractor, after the observation normaliser (if any)."""
        if self.obs_normalizer is not None:
            obs = self.obs_normalizer(obs)
        return super().extract_features(obs, features_extractor)

    # ---------------------------------------------------------------- acting
    def distribution(self, obs: PyTorchObs, target: bool = False) -> tuple[th.Tensor, th.Tensor]:
        """Mean and stddev [B, D] (normalised units) of the online or the target policy."""
        if target:
            features = self.extract_features(obs, self.actor_features_extractor_target)
            return self.actor_target(features)
        features = self.extract_features(obs, self.actor_features_extractor)
        return self.actor(features)

    def squash(self, samples: th.Tensor) -> th.Tensor:
        """The actions (normalised units) of Gaussian samples: ``tanh`` with ``squash_actions``, else themselves."""
        return th.tanh(samples) if self.squash_actions else samples

    def action_log_prob(self, samples: th.Tensor, mean: th.Tensor, stddev: th.Tensor) -> th.Tensor:
        """log pi(a|s) [...] of the actions ``squash(samples)`` (normalised units), summed over dimensions.

        The Gaussian's density of ``samples``; with ``squash_actions`` minus the tanh's log-Jacobian
        ``sum log(1 - tanh(u)^2)``, written stably as ``2 (log 2 - u - softplus(-2u))``.
        """
        log_prob = th.distributions.Normal(mean, stddev).log_prob(samples).sum(dim=-1)
        if self.squash_actions:
            log_prob = log_prob - (2.0 * (math.log(2.0) - samples - F.softplus(-2.0 * samples))).sum(dim=-1)
        return log_prob

    def teacher_epsilons(self, obs: PyTorchObs) -> th.Tensor:
        """The agent-chosen teacher bounds epsilon_i(o) [B, n_learned_epsilons] of the online policy."""
        if self.actor.epsilon_head is None:
            raise ValueError("this policy has no learned teacher epsilons (teacher_epsilon was not 'learned')")
        features = self.extract_features(obs, self.actor_features_extractor)
        _, _, hidden = self.actor.forward_with_hidden(features)
        return self.actor.epsilon_head(hidden)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        mean, stddev = self.distribution(observation)
        action = self.squash(mean if deterministic else mean + stddev * th.randn_like(mean))
        # Normalised -> env units; BasePolicy.predict then clips to the bounds.
        return self.action_low + 0.5 * (action + 1.0) * (self.action_high - self.action_low)

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._predict(obs, deterministic=deterministic)


class MultiInputMOMPOPolicy(MOMPOPolicy):
    """MOMPOPolicy for Dict observations (SB3's CombinedExtractor)."""

    def __init__(self, *args: Any, features_extractor_class: type[BaseFeaturesExtractor] = CombinedExtractor,
                 **kwargs: Any) -> None:  # fmt: skip
        super().__init__(*args, features_extractor_class=features_extractor_class, **kwargs)  # type: ignore[misc]


class CnnMOMPOPolicy(MOMPOPolicy):
    """MOMPOPolicy for image observations (SB3's NatureCNN features extractor), as SB3's ``CnnPolicy``."""

    def __init__(self, *args: Any, features_extractor_class: type[BaseFeaturesExtractor] = NatureCNN,
                 **kwargs: Any) -> None:  # fmt: skip
        super().__init__(*args, features_extractor_class=features_extractor_class, **kwargs)  # type: ignore[misc]


MlpPolicy = MOMPOPolicy
CnnPolicy = CnnMOMPOPolicy
MultiInputPolicy = MultiInputMOMPOPolicy
