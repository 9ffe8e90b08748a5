"""Networks of MO-MPO: a Gaussian policy, a categorical distributional critic, their targets and the duals.

Actions inside the policy and the critic are in normalised units: [-1, 1] maps to the action
space's bounds (SB3's convention for its replay buffer). ``predict`` returns env units.
"""

from __future__ import annotations

import copy
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, CombinedExtractor, FlattenExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn
from torch.nn import functional as F

from mompo_sb3.losses import inverse_softplus_dual, softplus_dual
from mompo_sb3.runtime import CompiledOrEager

DEFAULT_POLICY_ARCH = (256, 256, 256)
DEFAULT_CRITIC_ARCH = (512, 512, 256)


def layer_norm_mlp(input_dim: int, sizes: tuple[int, ...] | list[int]) -> nn.Sequential:
    """Linear -> LayerNorm -> tanh, then Linear -> ELU for each further size (the paper's torso)."""
    if not sizes:
        raise ValueError("a network needs at least one hidden layer")
    layers: list[nn.Module] = [nn.Linear(input_dim, sizes[0]), nn.LayerNorm(sizes[0]), nn.Tanh()]
    for prev, size in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Linear(prev, size), nn.ELU()]
    return nn.Sequential(*layers)


class EpsilonHead(nn.Module):
    """The paper's bottleneck (32, 16, ReLU) from the policy encoder to per-state teacher bounds.

    Output ``epsilon_i(o) = epsilon_max * (tanh(x_i) + 1) / 2`` in [0, epsilon_max].
    """

    def __init__(self, hidden_dim: int, n_outputs: int, epsilon_max: float) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(hidden_dim, 32), nn.ReLU(), nn.Linear(32, 16), nn.ReLU(), nn.Linear(16, n_outputs))
        nn.init.zeros_(self.net[-1].weight)
        nn.init.zeros_(self.net[-1].bias)  # start at epsilon_max / 2
        self.epsilon_max = float(epsilon_max)

    def forward(self, hidden: th.Tensor) -> th.Tensor:  # [B, n_outputs]
        return self.epsilon_max * 0.5 * (th.tanh(self.net(hidden)) + 1.0)


class GaussianActor(nn.Module):
    """Diagonal Gaussian: mean (no squashing, small init) and stddev = sp(x) * init_std / sp(0) + min_std.

    With ``n_epsilons > 0`` it also carries an :class:`EpsilonHead` (agent-chosen teacher bounds).
    """

    def __init__(self, features_dim: int, action_dim: int, net_arch, init_std: float, min_std: float,
                 n_epsilons: int = 0, epsilon_max: float = 1.0) -> None:  # fmt: skip
        super().__init__()
        self.encoder = layer_norm_mlp(features_dim, net_arch)
        self.mean_head = nn.Linear(net_arch[-1], action_dim)
        self.stddev_head = nn.Linear(net_arch[-1], action_dim)
        for head in (self.mean_head, self.stddev_head):
            nn.init.uniform_(head.weight, -1e-4, 1e-4)
            nn.init.zeros_(head.bias)
        self.init_std, self.min_std = init_std, min_std
        self._std_scale = init_std / F.softplus(th.zeros(())).item()
        self.epsilon_head = EpsilonHead(net_arch[-1], n_epsilons, epsilon_max) if n_epsilons else None

    def forward_with_hidden(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        hidden = self.encoder(features)  # [B, H]
        stddev = F.softplus(self.stddev_head(hidden)) * self._std_scale + self.min_std
        return self.mean_head(hidden), stddev, hidden

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:  # ([B, D], [B, D])
        mean, stddev, _ = self.forward_with_hidden(features)
        return mean, stddev


class DistributionalCritic(nn.Module):
    """Categorical critic with one head per reward objective, all in one network pass.

    Input concat(features, clip(action, -1, 1)); output logits [M, H, A].
    """

    def __init__(self, features_dim: int, action_dim: int, net_arch, n_heads: int, n_atoms: int) -> None:
        super().__init__()
        self.n_heads, self.n_atoms, self.features_dim = n_heads, n_atoms, features_dim
        self.torso = layer_norm_mlp(features_dim + action_dim, net_arch)
        self.logits = nn.Linear(net_arch[-1], n_heads * n_atoms)
        nn.init.uniform_(self.logits.weight, -1e-3, 1e-3)
        nn.init.zeros_(self.logits.bias)

    def forward(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        hidden = self.torso(th.cat([features, actions.clamp(-1.0, 1.0)], dim=-1))
        return self.logits(hidden).view(*features.shape[:-1], self.n_heads, self.n_atoms)


def _mixed_precision_forward(
    features: th.Tensor,  # [B, F] fp32, one row per state
    actions: th.Tensor,  # [N, B, D] fp32, N sampled actions per state
    weights: list[tuple[th.Tensor, th.Tensor]],  # (W^T low precision, b fp32): features part, action part, then layers
    norm_weight: th.Tensor,
    norm_bias: th.Tensor,
    norm_eps: float,
) -> th.Tensor:  # [N * B, H * A] fp32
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
        self.norm = self.critic.torso[1]

    def __call__(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """features [B, F], actions [N, B, D] -> logits [N, B, H, A]."""
        out = self._forward(features, actions, self.weights, self.norm.weight, self.norm.bias, self.norm.eps)
        return out.view(actions.shape[0], actions.shape[1], self.critic.n_heads, self.critic.n_atoms)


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
        policy (256, 256, 256) and critic (512, 512, 256).
    :param n_reward_heads: critic heads (one per reward objective); set by ``MOMPO``.
    :param n_objectives: number of temperatures; set by ``MOMPO``.
    :param n_atoms, v_min, v_max: categorical support of the critic.
    :param init_std: the policy's initial stddev (normalised units); ``min_std`` its floor.
    :param init_temperature, init_alpha_mean, init_alpha_stddev: initial dual values.
    :param per_dim_constraining: one alpha per action dimension (acme's default) or one in all.
    :param dual_learning_rate: Adam learning rate of the duals (paper: 1e-2).
    """

    actor_features_extractor: BaseFeaturesExtractor
    critic_features_extractor: BaseFeaturesExtractor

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
        if not (v_min < v_max):
            raise ValueError(f"v_min must be < v_max, got v_min={v_min!r}, v_max={v_max!r}")
        if int(n_atoms) < 2:
            raise ValueError(f"n_atoms must be >= 2, got {n_atoms!r}")
        if not (init_temperature > 0):
            raise ValueError(f"init_temperature must be > 0, got {init_temperature!r}")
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
        self.dual_kwargs = dict(
            init_temperature=float(init_temperature),
            init_alpha_mean=float(init_alpha_mean),
            init_alpha_stddev=float(init_alpha_stddev),
            per_dim_constraining=bool(per_dim_constraining),
        )
        self.dual_learning_rate = float(dual_learning_rate)
        self.n_learned_epsilons, self.epsilon_max = int(n_learned_epsilons), float(epsilon_max)
        self.register_buffer("atoms", th.linspace(self.v_min, self.v_max, self.n_atoms), persistent=False)
        low, high = th.as_tensor(action_space.low, dtype=th.float32), th.as_tensor(action_space.high, dtype=th.float32)
        self.register_buffer("action_low", low, persistent=False)
        self.register_buffer("action_high", high, persistent=False)
        self._build(lr_schedule)

    def _build(self, lr_schedule: Schedule) -> None:
        action_dim = int(self.action_space.shape[0])
        self.actor_features_extractor = self.make_features_extractor()
        self.critic_features_extractor = self.make_features_extractor()
        features_dim = self.actor_features_extractor.features_dim
        self.actor = GaussianActor(features_dim, action_dim, self.net_arch["pi"], self.init_std, self.min_std,
                                   self.n_learned_epsilons, self.epsilon_max)  # fmt: skip
        self.critic = DistributionalCritic(features_dim, action_dim, self.net_arch["qf"], self.n_reward_heads, self.n_atoms)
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
        self.actor.optimizer = self.optimizer_class(actor_params, lr=lr_schedule(1), **self.optimizer_kwargs)
        self.critic.optimizer = self.optimizer_class(critic_params, lr=lr_schedule(1), **self.optimizer_kwargs)
        self.dual_optimizer = th.optim.Adam(self.duals.parameters(), lr=self.dual_learning_rate, fused=True)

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
            features_extractor_class=self.features_extractor_class,
            features_extractor_kwargs=self.features_extractor_kwargs,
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

    # ---------------------------------------------------------------- acting
    def distribution(self, obs: PyTorchObs, target: bool = False) -> tuple[th.Tensor, th.Tensor]:
        """Mean and stddev [B, D] (normalised units) of the online or the target policy."""
        if target:
            features = self.extract_features(obs, self.actor_features_extractor_target)
            return self.actor_target(features)
        features = self.extract_features(obs, self.actor_features_extractor)
        return self.actor(features)

    def teacher_epsilons(self, obs: PyTorchObs) -> th.Tensor:
        """The agent-chosen teacher bounds epsilon_i(o) [B, n_learned_epsilons] of the online policy."""
        if self.actor.epsilon_head is None:
            raise ValueError("this policy has no learned teacher epsilons (teacher_epsilon was not 'learned')")
        features = self.extract_features(obs, self.actor_features_extractor)
        _, _, hidden = self.actor.forward_with_hidden(features)
        return self.actor.epsilon_head(hidden)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        mean, stddev = self.distribution(observation)
        action = mean if deterministic else mean + stddev * th.randn_like(mean)
        # Normalised -> env units; BasePolicy.predict then clips to the bounds.
        return self.action_low + 0.5 * (action + 1.0) * (self.action_high - self.action_low)

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._predict(obs, deterministic=deterministic)


class MultiInputMOMPOPolicy(MOMPOPolicy):
    """MOMPOPolicy for Dict observations (SB3's CombinedExtractor)."""

    def __init__(self, *args, features_extractor_class: type[BaseFeaturesExtractor] = CombinedExtractor, **kwargs) -> None:
        super().__init__(*args, features_extractor_class=features_extractor_class, **kwargs)


MlpPolicy = MOMPOPolicy
MultiInputPolicy = MultiInputMOMPOPolicy
