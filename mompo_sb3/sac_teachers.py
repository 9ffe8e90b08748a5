"""SAC with teacher objectives: Stable-Baselines3's SAC update, plus MO-MPO's E-step and weighted fit for teachers."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, ReplayBufferSamples, Schedule

from mompo_sb3.losses import DUAL_PARAMETER_FLOOR, mstep_loss, temperature_dual
from mompo_sb3.mompo import MOMPO, NonFiniteError
from mompo_sb3.objectives import ValueObjective
from mompo_sb3.policies import MOMPOPolicy
from mompo_sb3.update import value_objective_q

#: SAC's networks, as MOMPO's policy builds them: ReLU MLPs of 256x256, a tanh-squashed Gaussian with a clipped
#: log-stddev head, two scalar critics (clipped double Q). ``policy_kwargs`` given to the class win key by key.
SAC_POLICY_KWARGS: dict[str, Any] = {
    "squash_actions": True,
    "n_critics": 2,
    "critic_type": "scalar",
    "torso": "relu",
    "actor_heads": "sac",
    "net_arch": {"pi": [256, 256], "qf": [256, 256]},
}


class SACWithTeachers(MOMPO):
    """Soft Actor-Critic (Haarnoja et al. 2018) with frozen teachers as extra objectives.

    Without teachers each gradient step is SB3's ``SAC.train`` step, in its order: the entropy
    coefficient's step (SAC's rule, from the current policy's sample at s), the critics' step on the
    soft target ``r + gamma (1 - d) (min_i Q'_i(s', a') - alpha log pi(a'|s'))`` (``a'`` one sample of
    the current policy, alpha before its step), then the actor's step on ``alpha log pi(a|s) -
    min_i Q_i(s, a)`` with the updated critics, and a Polyak update of the target critics every
    ``target_update_interval`` steps (tested equal to SB3's ``SAC`` from the same weights and batch).

    Each teacher is MO-MPO's value objective ``log pi_T(a|s)`` (or ``teacher_objective="log_ratio"``) with its
    own bound: ``n_action_samples`` samples of the current policy at s, its temperature dual, and its improved
    distribution's weighted likelihood added to the actor's loss. The task's step is SAC's, in reward units, so
    the balance between task and teachers depends on the reward's scale (``reward_scale``), not on a task bound:
    use :class:`~mompo_sb3.MOMPO` where the composition under per-objective bounds is the point.

    Shares MOMPO's machinery: the policy (observation normalisation, SimBa-style critic encoders through
    ``policy_kwargs``), teachers and their trust model, replay, ``reward_scale``, saving and loading (a model saved
    by MOMPO with SAC's task step loads here with ``SACWithTeachers.load``).

    :param ent_coef: ``"auto"`` (learned from 1.0, SAC's default), ``"auto_<init>"``, or a fixed float > 0.
    :param target_entropy: ``"auto"`` (``-dim(A)``) or a float.
    :param target_update_interval: gradient steps between Polyak updates of the target critics.
    :param value_objectives: extra :class:`~mompo_sb3.objectives.ValueObjective` (fixed bounds), fitted as teachers are.
    :param teachers, teacher_epsilon, teacher_objective: as :class:`~mompo_sb3.MOMPO`'s
        (fixed bounds only; a negative bound moves away from that teacher).
    :param n_action_samples: samples of the current policy per state for the teachers' E-step (>= 2).
    :param max_grad_norm: global gradient-norm clipping of actor and critic (``None``: none, SB3's SAC).
    :param bf16_critic: the critics' passes under bfloat16 autocast (not the paper's; fp32 by default).

    The other parameters are SB3's ``SAC``'s, with its defaults.
    """

    def __init__(
        self,
        policy: str | type[MOMPOPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        ent_coef: str | float = "auto",
        target_update_interval: int = 1,
        target_entropy: str | float = "auto",
        value_objectives: Sequence[ValueObjective] = (),
        teachers: Sequence[Any] | Mapping[str, Any] = (),
        teacher_epsilon: float | Sequence[float] = 0.1,
        teacher_objective: str = "log_prob",
        n_action_samples: int = 8,
        reward_scale: float | str | None = None,
        warmup_actions: str = "uniform",
        init_temperature: float = 10.0,
        dual_learning_rate: float = 1e-2,
        max_grad_norm: float | None = None,
        bf16_critic: bool | str = False,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if isinstance(ent_coef, bool) or not (
            isinstance(ent_coef, str) or (isinstance(ent_coef, (int, float)) and ent_coef > 0)
        ):
            raise ValueError(f"ent_coef must be 'auto', 'auto_<initial value>' or a number > 0, got {ent_coef!r}")
        # the requests, under the names MOMPO's former SAC task step saved them (its zips load here)
        self.entropy_coef, self.target_entropy = ent_coef, target_entropy
        if max_grad_norm is not None and not (max_grad_norm > 0):
            raise ValueError(f"max_grad_norm must be None or a number > 0, got {max_grad_norm!r}")
        if isinstance(teacher_epsilon, str):
            raise ValueError(
                f"SACWithTeachers takes fixed teacher bounds (a number, or one per teacher), got {teacher_epsilon!r}; "
                "agent-chosen bounds ('learned') need MOMPO"
            )
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=n_steps,
            # the task objective is the critic's reward head; its bound and temperature take no part in the step
            epsilon=0.1,
            action_penalty_epsilon=None,
            value_objectives=value_objectives,
            teachers=teachers,
            teacher_epsilon=teacher_epsilon,
            teacher_objective=teacher_objective,
            n_action_samples=n_action_samples,
            reward_scale=reward_scale,
            bootstrap_policy="online",
            warmup_actions=warmup_actions,
            init_temperature=init_temperature,
            dual_learning_rate=dual_learning_rate,
            target_update_period=target_update_interval,
            max_grad_norm=math.inf if max_grad_norm is None else float(max_grad_norm),
            bf16={"target": False, "critic": bf16_critic},
            compile="none",
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs={**SAC_POLICY_KWARGS, **(policy_kwargs or {})},
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )

    def _entropy_setting(self) -> tuple[float, bool, float]:
        """(initial alpha, learned?, target entropy) from ``ent_coef`` and ``target_entropy``."""
        value, allowed = self.entropy_coef, "'auto', 'auto_<initial value > 0>' or a finite number > 0"
        if isinstance(value, str):
            try:
                init = 1.0 if value == "auto" else float(value[5:]) if value.startswith("auto_") else math.nan
            except ValueError:
                init = math.nan
            learned = True
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            init, learned = float(value), False
        else:
            init, learned = math.nan, False
        if not (init > 0 and math.isfinite(init)):
            raise ValueError(f"ent_coef must be {allowed}, got {value!r}")
        target = self.target_entropy
        action_dim = int(math.prod(self.action_space.shape or (1,)))
        if isinstance(target, str) and target == "auto":
            target_value = -float(action_dim)
        elif isinstance(target, (int, float)) and not isinstance(target, bool) and math.isfinite(target):
            target_value = float(target)
        else:
            raise ValueError(f"target_entropy must be 'auto' (-dim(A) = {-action_dim}) or a finite number, got {target!r}")
        return init, learned, target_value

    def _extra_policy_kwargs(self) -> dict[str, Any]:
        # read at set-up (and again at load): the gradient step takes the target entropy from here
        init, learned, self._target_entropy_value = self._entropy_setting()
        return {"init_entropy_coef": init, "learn_entropy_coef": learned}

    @property
    def ent_coef(self) -> float:
        """The entropy coefficient alpha now (in the critic's units)."""
        log_alpha = self.policy.log_entropy_coef
        assert log_alpha is not None
        return float(log_alpha.detach().exp())

    @property
    def target_update_interval(self) -> int:
        return self.target_update_period

    def _gradient_step(self, data: ReplayBufferSamples) -> dict[str, th.Tensor]:
        """One SAC gradient step in SB3's order (entropy coefficient, critics, actor), the teachers' fit in the
        actor's; returns its losses and statistics by name (no gradient)."""
        policy, config = self.policy, self._update_functions().config
        rewards = data.rewards.index_select(1, config.reward_columns)[:, :1]  # [B, 1] the task's column
        discounts = data.discounts if data.discounts is not None else self.gamma
        # The current policy's sample at s (SB3: actor.action_log_prob), its log-density for the entropy terms.
        actor_features = policy.extract_features(data.observations, policy.actor_features_extractor)
        mean, stddev = policy.actor(actor_features)  # [B, D]
        samples = mean + stddev * th.empty_like(mean).normal_()  # [B, D] (as torch's Normal.rsample draws)
        actions_pi = policy.squash(samples)
        log_prob = self._log_prob(samples, mean, stddev)  # [B]
        # 1. The entropy coefficient: SAC's rule; the step below uses alpha from before it.
        log_alpha = policy.log_entropy_coef
        assert log_alpha is not None  # SAC's policy always has one (ent_coef)
        alpha = log_alpha.detach().exp()
        zero = th.zeros((), device=mean.device)
        entropy_coef_loss = zero
        if log_alpha.requires_grad:
            entropy_coef_loss = -(log_alpha * (log_prob.detach() + self._target_entropy_value)).mean()
        # 2. The critics on the soft target.
        with th.no_grad():
            next_features = policy.extract_features(data.next_observations, policy.actor_features_extractor)
            next_mean, next_stddev = policy.actor(next_features)
            next_samples = next_mean + next_stddev * th.empty_like(next_mean).normal_()
            next_log_prob = self._log_prob(next_samples, next_mean, next_stddev)  # [B]
            target_features = policy.extract_features(data.next_observations, policy.critic_features_extractor_target)
            with self._autocast():
                next_q = policy.lowest_q(policy.critic_target(target_features, policy.squash(next_samples)))
            next_q = next_q.float() - alpha * next_log_prob  # [B]
            target_q = rewards + (1.0 - data.dones) * discounts * next_q.unsqueeze(-1)  # [B, 1]
        critic_features = policy.extract_features(data.observations, policy.critic_features_extractor)
        with self._autocast():
            current_q = policy.critic(critic_features, data.actions)  # [B, C * R, 1]
        current_q = current_q.float().view(current_q.shape[0], policy.n_critics, -1)[:, :, 0]  # [B, C] the task's
        critic_loss = 0.5 * (current_q - target_q).square().mean(dim=0).sum()
        self._step(self.critic.optimizer, critic_loss + entropy_coef_loss, "critic_loss", critic_loss,
                   others=(policy.dual_optimizer,))  # fmt: skip
        # 3. The actor, with the updated critics (their weights as constants), and the teachers' weighted fit.
        weights = {name: value.detach() for name, value in policy.critic.named_parameters()}
        with th.no_grad():
            features = policy.extract_features(data.observations, policy.critic_features_extractor)
        with self._autocast():
            q_pi = policy.lowest_q(th.func.functional_call(policy.critic, weights, (features, actions_pi)))
        actor_loss = (alpha * log_prob - q_pi.float()).mean()
        stats: dict[str, th.Tensor] = {}
        teacher_loss, temperature_loss = zero, zero
        if self.value_objectives:
            teacher_loss, temperature_loss, stats = self._teacher_fit(data.observations, mean, stddev)
        self._step(self.actor.optimizer, actor_loss + teacher_loss + temperature_loss, "actor_loss", actor_loss,
                   others=(policy.dual_optimizer,))  # fmt: skip
        with th.no_grad():
            for parameter in policy.duals.parameters():
                parameter.clamp_(min=DUAL_PARAMETER_FLOOR)
        return {
            "critic_loss": critic_loss.detach(),
            "actor_loss": actor_loss.detach(),
            "teacher_loss": teacher_loss.detach(),
            "entropy_coef_loss": entropy_coef_loss.detach(),
            "entropy_coef": alpha,
            "entropy": -log_prob.detach().mean(),
            "policy_stddev": stddev.detach().mean(),
            **stats,
        }

    def _autocast(self) -> th.autocast:
        """bfloat16 autocast of the critics' passes where ``bf16_critic`` is on (a no-op otherwise)."""
        return th.autocast(self.device.type, dtype=th.bfloat16, enabled=bool(self.bf16_critic))

    @staticmethod
    def _log_prob(samples: th.Tensor, mean: th.Tensor, stddev: th.Tensor) -> th.Tensor:
        """log pi(tanh(u)|s) as SB3's squashed Gaussian takes it: the tanh's log-Jacobian as ``log(1 - tanh(u)^2 +
        1e-6)`` (MOMPO's policy uses the exact form; the two differ where |u| is large)."""
        log_prob = th.distributions.Normal(mean, stddev).log_prob(samples).sum(dim=-1)
        return log_prob - th.log(1.0 - th.tanh(samples).pow(2) + 1e-6).sum(dim=-1)

    def _teacher_fit(self, observations, mean: th.Tensor, stddev: th.Tensor):
        """The teachers' E-step on N samples of the current policy at s, and the M-step's weighted likelihood of
        their improved distributions (decoupled around the current policy): (fit loss, temperature loss, stats)."""
        policy, config = self.policy, self._update_functions().config
        with th.no_grad():
            mean_old, stddev_old = mean.detach(), stddev.detach()
            sampled = mean_old + stddev_old * th.randn((self.n_action_samples, *mean.shape), device=mean.device)
            actions = policy.squash(sampled)  # [N, B, D]
            q_values = th.stack(value_objective_q(self.value_objectives, observations, actions, sampled, mean_old,
                                                  stddev_old))  # fmt: skip  # [T, N, B]
        index = th.arange(1, len(self.objectives), device=mean.device)  # the teachers' temperatures (0: the task's)
        temperatures, epsilons = policy.duals.temperatures()[index], config.epsilons[index]
        e = temperature_dual(q_values, temperatures, epsilons)
        alpha_mean, alpha_stddev = policy.duals.alphas()
        fit = mstep_loss(sampled, e.weights.sum(dim=0), mean, stddev, mean_old, stddev_old, alpha_mean.detach(),
                         alpha_stddev.detach(), 1.0, 1.0)  # fmt: skip
        stats = {}
        for k, objective in enumerate(self.value_objectives):
            stats[f"{objective.name}/temperature"] = temperatures[k].detach()
            stats[f"{objective.name}/kl_q_rel"] = (e.kl[k] / epsilons[k]).detach()
            stats[f"{objective.name}/q_mean"] = q_values[k].mean()
        return fit.policy_loss, e.temperature_loss, stats

    def _step(self, optimizer: th.optim.Optimizer, loss: th.Tensor, name: str, logged: th.Tensor,
              others: Sequence[th.optim.Optimizer] = ()) -> None:  # fmt: skip
        """Backward ``loss`` and step ``optimizer`` (and ``others``, whose parameters it also reaches), after
        clipping and a finiteness check; a non-finite loss or gradient raises before this step."""
        for opt in (optimizer, *others):
            opt.zero_grad(set_to_none=True)
        loss.backward()
        # the gradient's norm (checked below); with max_grad_norm None (inf) the clip scales by exactly 1
        norm = th.nn.utils.clip_grad_norm_(optimizer.param_groups[0]["params"], self.max_grad_norm, foreach=True)
        if not (bool(th.isfinite(loss.detach())) and bool(th.isfinite(norm))):
            raise NonFiniteError(
                f"SACWithTeachers update {self._n_updates}: non-finite {name}={float(logged)} or its gradient; training "
                "stopped before this step (the critics and the entropy coefficient step before the actor). Check the "
                "rewards and observations for NaN/inf (VecCheckNan helps) and the teachers' log-densities."
            )
        for opt in (optimizer, *others):
            opt.step()


__all__ = ["SAC_POLICY_KWARGS", "SACWithTeachers"]
