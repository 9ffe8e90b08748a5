"""MO-MPO (Abdolmaleki et al. 2020) as a Stable-Baselines3 off-policy algorithm."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar, NamedTuple, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, ReplayBufferSamples, Schedule
from stable_baselines3.common.utils import get_parameters_by_name, polyak_update

from mompo_sb3 import runtime, update
from mompo_sb3.buffers import MultiRewardReplayBuffer
from mompo_sb3.losses import DUAL_PARAMETER_FLOOR
from mompo_sb3.objectives import ActionPenalty, Objective, RewardObjective, ValueObjective
from mompo_sb3.policies import (
    AutocastCritic,
    CnnMOMPOPolicy,
    CriticEnsemble,
    DistributionalCritic,
    EncodedCritic,
    GaussianActor,
    LowPrecisionCritic,
    MOMPOPolicy,
    MultiInputMOMPOPolicy,
    check_critic_and_duals,
    low_precision_critic,
)
from mompo_sb3.teachers import TeacherObjective, build_teacher_objectives

SelfMOMPO = TypeVar("SelfMOMPO", bound="MOMPO")

#: Which policy's samples at s' the critic's target and the E-step evaluate (``MOMPO(bootstrap_policy=...)``).
BOOTSTRAP_POLICIES = ("target", "online")
#: Which policy the M-step's trust regions bound the KL from (``MOMPO(trust_region_policy=...)``).
TRUST_REGION_POLICIES = ("sampling", "target")
#: What acts during the ``learning_starts`` warm-up (``MOMPO(warmup_actions=...)``).
WARMUP_ACTIONS = ("uniform", "policy")
#: What ``torch.compile`` compiles (``MOMPO(compile=...)``).
COMPILE_MODES = ("none", "target", "update")
#: ``reward_scale="auto"``: the least mean absolute reward it divides by (so at most 100x), and how often (updates)
#: it re-reads the replay buffer.
REWARD_SCALE_FLOOR = 0.01
REWARD_SCALE_PERIOD = 1000


class UpdateFunctions(NamedTuple):
    """The update as ``MOMPO`` runs it: compiled (``compile="update"``) or eager, and the eager originals."""

    config: update.UpdateConfig
    distributions: Callable[..., update.TargetPass]  # (next_obs, rewards, discounts, noise) -> TargetPass
    losses: Callable[..., tuple[update.Losses, dict[str, th.Tensor]]]  # (obs, actions, next_obs, target)
    eager_distributions: Callable[..., update.TargetPass]
    eager_losses: Callable[..., tuple[update.Losses, dict[str, th.Tensor]]]


#: The policy's defaults for the keys MOMPO reads from ``policy_kwargs`` (MOMPOPolicy's own defaults).
POLICY_SETTING_DEFAULTS = {"v_min": -150.0, "v_max": 150.0, "n_atoms": 51, "epsilon_max": 1.0}


def _policy_settings(policy_kwargs: Mapping[str, Any]) -> tuple[float, float, int, float]:
    """(v_min, v_max, n_atoms, epsilon_max) from ``policy_kwargs`` (defaults where absent); a value that is not a
    number is a ValueError naming the key."""
    values = []
    for key, default in POLICY_SETTING_DEFAULTS.items():
        value = policy_kwargs.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError(f"policy_kwargs {key}={value!r} must be a number")
        values.append(int(value) if key == "n_atoms" and float(value).is_integer() else float(value))
    v_min, v_max, n_atoms, epsilon_max = values
    return v_min, v_max, n_atoms, epsilon_max  # type: ignore[return-value]


def _register_suite_ids(env: Any) -> None:
    """An id of the suite (``"mompo/..."``) works without importing ``mompo_envs`` first."""
    if isinstance(env, str) and env.startswith("mompo/"):
        import mompo_envs  # noqa: F401  (registers the ids)


class NonFiniteError(FloatingPointError):
    """A loss or gradient of an MO-MPO update was NaN or infinite; no parameter was changed."""


class MOMPO(OffPolicyAlgorithm):
    """Multi-Objective Maximum a Posteriori Policy Optimisation.

    Each objective k (the task reward, extra reward streams, value objectives such as the
    action penalty or a teacher's log-density) gets its own improved distribution
    ``q_k ∝ pi_old · exp(Q_k / eta_k)``, whose temperature ``eta_k`` is tuned by its dual so
    that ``KL(q_k || pi_old) = epsilon_k``: epsilon is the objective's preference, free of the
    scale of its Q. The policy then fits ``sum_k q_k`` by weighted maximum likelihood under
    decoupled KL trust regions on the mean and the stddev (the M-step). The critic is
    categorical (distributional), trained on n-step targets bootstrapped from the mixture of
    the target critic over N target-policy samples; targets are hard copies every
    ``target_update_period`` updates.

    Defaults are the paper's appendix (acme): batch 256, replay 1e6, lr 1e-4, dual lr 1e-2,
    policy (256, 256, 256) and critic (512, 512, 256), 51 atoms, gamma 0.99, 20 action
    samples, initial temperature 10, eps_mean 5e-3, eps_stddev 5e-6 per dimension, task
    epsilon 0.1, target period 100, one gradient step per 8 env steps.

    :param policy: ``"MlpPolicy"`` or ``"MultiInputPolicy"`` (Dict observations) or a class.
    :param env: the environment (Box action space only) or its Gymnasium id.
    :param learning_rate: Adam learning rate of the policy and the critic (or a schedule).
    :param buffer_size: replay capacity (transitions).
    :param learning_starts: env steps collected before training starts (uniform random actions,
        or the policy's: ``warmup_actions``).
    :param batch_size: states per gradient step (B).
    :param tau: 1.0 (default): hard target copies every ``target_update_period`` updates;
        < 1: Polyak averaging with this rate every ``target_update_period`` updates instead.
    :param gamma: discount.
    :param train_freq: update the model every ``train_freq`` env steps (int or (n, "step"|"episode")).
        With ``n_envs`` > 1 a "step" is one step of the vector env (``n_envs`` transitions).
    :param gradient_steps: gradient steps per training round (-1: as many as transitions collected).
    :param n_steps: n-step returns for the critic target (acme's default 5; Dict observations need 1).
    :param epsilon: KL bound of the task reward objective, in (0, log N). ``None`` drops the
        task-reward critic (then ``vector_rewards`` must give the reward objectives).
    :param vector_rewards: the bounds of the extra reward streams, one per entry of ``info["vector_reward"]``
        in its order: a mapping name -> bound (``{"forward": 0.1, "jump": 0.05}``) or a sequence of bounds
        (named ``reward_1``, ...); each gets its own critic head.
    :param action_penalty_epsilon: bound of the action-penalty objective
        ``-||a - clip(a)||`` (acme's default 1e-3; ``None`` disables it).
    :param value_objectives: extra :class:`~mompo_sb3.objectives.ValueObjective` (e.g. teachers).
    :param teachers: frozen teacher policies (:class:`~mompo_sb3.teachers.Teacher`,
        :class:`~mompo_sb3.teachers.SwitchingTeacher`, paths of SB3 zips, or names of shipped
        teachers such as ``"point_mass-line-x"``), a list (named
        ``teacher_0``, ...) or a mapping name -> teacher. Each becomes the value objective
        ``Q_T = log pi_T(a|s)`` with its own bound and temperature (parallel composition).
    :param teacher_epsilon: one bound for all teachers, one per teacher, or ``"learned"``: the
        policy chooses a per-state bound epsilon_i(o) in [0, epsilon_max] through a
        bottleneck head (see docs/teachers.md). A negative bound moves away from that teacher.
    :param teacher_objective: each teacher's per-action objective: ``"log_prob"`` (default),
        ``Q_T = log pi_T(a|s)``, whose E-step target is always narrower than the policy (fixed point:
        the teacher's mode); or ``"log_ratio"``, ``log pi_T(a|s) - log pi_old(a|s)``, the per-action
        form of the paper's ``-KL(pi || pi_T)`` (fixed point: the teacher's distribution). See
        docs/algorithm.md, "The teacher objective".
    :param n_action_samples: N, actions sampled per state in the E-step.
    :param epsilon_mean, epsilon_stddev: M-step trust-region bounds per action dimension.
    :param reparam_weight: beta >= 0. With beta > 0 the M-step also takes beta times the pathwise
        (reparameterised, SAC-style) estimate of the task objective's own M-step gradient,
        ``-E_eps[Q_task(s', mu + sigma eps)] / eta_task`` through the online critic's action
        gradient (:func:`mompo_sb3.update.pathwise_step`); the KL trust regions still bound
        the step. 0 (default): the paper's MO-MPO. Needs the task objective (``epsilon`` set).
    :param reward_scale: ``None`` (default): the rewards as stored. A float > 0 multiplies every reward
        column of each sampled batch (the critics then learn ``reward_scale`` times the return: scale
        ``v_min``/``v_max`` with it for a categorical critic). ``"auto"`` (MR.Q's reward scaling, scalar
        critics only): each column is divided by its mean absolute reward over the replay buffer, at
        least ``REWARD_SCALE_FLOOR`` (so at most 1 / floor times), recomputed every
        ``REWARD_SCALE_PERIOD`` updates, so that the critic's values stay ~1 / (1 - gamma) whether the
        rewards are 0.01 (a humanoid on the floor) or 1 per step; at each new read the critics' outputs
        (online and target) and the reward objectives' temperatures (and SACWithTeachers' entropy coefficient) are multiplied
        by new / old, so no value changes in reward units. The buffer keeps the env's rewards;
        logged as ``train/reward_scale`` (the task column's); ``train/<objective>/q_mean`` is then in the
        scaled units (:meth:`reward_scales` divides them out). ``"auto"`` reads the stored rewards, so do
        not combine it with ``VecNormalize(norm_reward=True)`` (which scales them again at sampling).
    :param bootstrap_policy: ``"target"`` (default, the paper's and acme's): the N actions at s' that
        the critic's target and the E-step evaluate are samples of the target policy, which is also
        the M-step's trust-region reference. ``"online"``: of the current policy (SAC's bootstrap);
        the trust regions are then relative to the current policy and bound nothing across updates,
        so use it with ``trust_region_policy="target"``.
    :param trust_region_policy: the policy the M-step's KL trust regions are measured from:
        ``"sampling"`` (default) the one whose samples the E-step weighs (the target policy, or the current
        one with ``bootstrap_policy="online"``); ``"target"``: the target policy always. With online
        samples and Polyak targets (``tau`` < 1, ``target_update_period=1``) each update's E-step moves
        from the current policy while the bounds hold the policy within ``epsilon_mean`` /
        ``epsilon_stddev`` of its lagged average (the two are the same with target samples).
    :param warmup_actions: what acts during the ``learning_starts`` warm-up: ``"uniform"`` (default,
        SB3's: uniform random actions) or ``"policy"`` (samples of the current policy, as after the
        warm-up). ``"policy"`` is for a model that continues without its replay buffer: it refills the
        buffer with its own behaviour rather than with random flailing (``teachers/train.py --resume``
        sets it, with ``learning_starts`` a refill past the loaded steps).
    :param init_temperature: initial value of every temperature (> 0). Adam moves the
        temperature's softplus parameter by about ``dual_learning_rate`` per step, so a large
        temperature adapts additively (about 0.01 per step at the default).
    :param dual_learning_rate: Adam learning rate of temperatures and alphas.
    :param target_update_period: updates between target updates.
    :param max_grad_norm: global gradient-norm clipping of policy and critic (acme: 40).
    :param bf16: which of the update's passes run in bfloat16 (:func:`mompo_sb3.runtime.bf16_requests`): ``False``
        (default, fp32 throughout); ``"target"``: the target critic over the B·N sampled pairs with bfloat16 matrix
        products (a bf16 snapshot of the target, refreshed at each target update; fp32 activations; several times
        faster on CPUs with AMX); ``"critic"``: the online critic's forward and backward (batch B) under bfloat16
        autocast (fp32 master weights, optimizer and loss; about 2x faster critic training with AMX or a bf16 GPU);
        ``True``: both; ``"auto"``: both where the device has bf16 natively (:func:`mompo_sb3.runtime.native_bf16`:
        AVX512-BF16/AMX CPUs, bf16 GPUs), fp32 elsewhere, decided again when a saved model is loaded; or a mapping
        part -> ``True``/``False``/``"auto"``. A part forced on a device that emulates bf16 (AVX2-only CPUs: ~10x
        slower than fp32) warns. The policy, the E-step and the M-step stay fp32. bf16 costs learning where rewards
        are small (docs/benchmarks.md). The effective settings are ``model.bf16_target`` and ``model.bf16_critic``,
        the requests ``model.bf16_target_request`` and ``model.bf16_critic_request``.
    :param compile: what ``torch.compile`` compiles (falls back to eager with a warning if compilation fails):
        ``"target"`` (default) the bf16 target pass alone (fuses the activations between the bf16 products;
        some seconds at the first update; nothing unless ``bf16`` runs the target in bf16); ``"update"`` the whole
        update: the target pass, the online critic and policy passes, the E-step, the M-step and the losses,
        with their backward (one fused graph instead of hundreds of small ops; ~5-15 s of compilation at the
        first update on 2 CPU cores; the per-state bisection of learned teacher bounds stays eager);
        ``"none"``: eager throughout. ``True``/``False`` mean ``"update"``/``"none"``.
    :param policy_kwargs: the policy's keywords (:class:`~mompo_sb3.policies.MOMPOPolicy`): its networks, and
        the critic's categorical support, ``v_min`` and ``v_max`` (default -150, 150; about
        ``±max|r| / (1 - gamma)``) and ``n_atoms`` (default 51), and ``epsilon_max`` (default 1.0, < log N),
        the upper end of learned teacher bounds. The dict given is not changed.

    The process-wide CPU settings (denormal flushing during updates, glibc's allocator keeping freed memory)
    are :data:`mompo_sb3.runtime.CPU_SETTINGS`, on by default (:func:`mompo_sb3.runtime.configure`).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": MOMPOPolicy,
        "MultiInputPolicy": MultiInputMOMPOPolicy,
        "CnnPolicy": CnnMOMPOPolicy,
    }
    policy: MOMPOPolicy
    actor: GaussianActor
    critic: DistributionalCritic | EncodedCritic | CriticEnsemble
    critic_target: DistributionalCritic | EncodedCritic | CriticEnsemble
    _low_precision_target: LowPrecisionCritic | AutocastCritic | None
    _reward_scale_cache: th.Tensor | None
    _update: UpdateFunctions | None

    def __init__(
        self,
        policy: str | type[MOMPOPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-4,
        buffer_size: int = 1_000_000,
        learning_starts: int = 1000,
        batch_size: int = 256,
        tau: float = 1.0,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 8,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 5,
        epsilon: float | None = 0.1,
        vector_rewards: Mapping[str, float] | Sequence[float] | None = None,
        action_penalty_epsilon: float | None = 1e-3,
        value_objectives: Sequence[ValueObjective] = (),
        teachers: Sequence[Any] | Mapping[str, Any] = (),
        teacher_epsilon: float | Sequence[float] | str = 0.1,
        teacher_objective: str = "log_prob",
        n_action_samples: int = 20,
        epsilon_mean: float = 5e-3,
        epsilon_stddev: float = 5e-6,
        reparam_weight: float = 0.0,
        reward_scale: float | str | None = None,
        bootstrap_policy: str = "target",
        trust_region_policy: str = "sampling",
        warmup_actions: str = "uniform",
        init_temperature: float = 10.0,
        dual_learning_rate: float = 1e-2,
        target_update_period: int = 100,
        max_grad_norm: float = 40.0,
        bf16: bool | str | Mapping[str, bool | str] = False,
        compile: str | bool = "target",
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        _register_suite_ids(env)
        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size,
            learning_starts,
            batch_size,
            tau,
            gamma,
            train_freq,
            gradient_steps,
            action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=n_steps,
            # a copy: the keys MOMPO adds (n_objectives, the support, ...) must not reach the caller's dict
            policy_kwargs=None if policy_kwargs is None else dict(policy_kwargs),
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
            sde_support=False,
            supported_action_spaces=(spaces.Box,),
            support_multi_env=True,
        )
        self.n_action_samples = int(n_action_samples)
        self.epsilon_mean, self.epsilon_stddev = float(epsilon_mean), float(epsilon_stddev)
        self.reparam_weight = float(reparam_weight)
        self.reward_scale = reward_scale
        self._reward_scale_values: np.ndarray | None = None  # "auto": the scales the critics' values are in (saved)
        self.bootstrap_policy = bootstrap_policy
        self.trust_region_policy = trust_region_policy
        self.warmup_actions = warmup_actions
        self.init_temperature = float(init_temperature)
        self.dual_learning_rate = float(dual_learning_rate)
        # the critic's support and the learned bounds' range are the policy's (policy_kwargs), read here for the update
        self.v_min, self.v_max, self.n_atoms, self.teacher_epsilon_max = _policy_settings(self.policy_kwargs)
        self.target_update_period = int(target_update_period)
        self.max_grad_norm = float(max_grad_norm)
        # What was asked (True, False or "auto"); the effective flags self.bf16_target / self.bf16_critic
        # are resolved for the device in _setup_model (again at load: a model moves between machines).
        requests = runtime.bf16_requests(bf16)
        self.bf16_target_request, self.bf16_critic_request = requests["target"], requests["critic"]
        self.bf16_target = self.bf16_critic = False
        self.compile = compile
        teacher_objectives = build_teacher_objectives(teachers, teacher_epsilon, teacher_objective)
        self.objectives = self._build_objectives(
            epsilon, vector_rewards, action_penalty_epsilon, [*value_objectives, *teacher_objectives],
        )  # fmt: skip
        if _init_setup_model:
            self._setup_model()

    # ------------------------------------------------------------------ set-up
    def _build_objectives(self, epsilon, vector_rewards, action_penalty_epsilon, value_objectives):
        objectives: list[Objective] = []
        if epsilon is not None:
            objectives.append(RewardObjective("task", epsilon, reward_index=0))
        if isinstance(vector_rewards, Mapping):
            named = [(str(name), eps) for name, eps in vector_rewards.items()]
        elif vector_rewards is None:
            named = []
        elif isinstance(vector_rewards, (str, bytes)) or not isinstance(vector_rewards, Sequence):
            raise TypeError(
                "vector_rewards must be a mapping name -> bound or a sequence of bounds (one per entry of "
                f'info["vector_reward"]), got {vector_rewards!r}'
            )
        else:
            named = [(f"reward_{i + 1}", eps) for i, eps in enumerate(vector_rewards)]
        for i, (name, eps) in enumerate(named):
            objectives.append(RewardObjective(name, eps, reward_index=i + 1))
        if not objectives:
            raise ValueError("MOMPO needs at least one reward objective: give epsilon or vector_rewards")
        if action_penalty_epsilon is not None:
            objectives.append(ActionPenalty(epsilon=action_penalty_epsilon))
        for objective in value_objectives:
            if not isinstance(objective, ValueObjective):
                raise TypeError(f"value_objectives must be ValueObjective instances, got {type(objective).__name__}")
            objectives.append(objective)
        return objectives

    def _validate(self) -> None:
        if self.n_action_samples < 2:
            raise ValueError(f"n_action_samples must be >= 2, got {self.n_action_samples}")
        for objective in self.objectives:
            objective.validate(self.n_action_samples)
        names = [objective.name for objective in self.objectives]
        if len(set(names)) != len(names):
            raise ValueError(f"objective names must be unique, got {names}")
        for name, value in (("epsilon_mean", self.epsilon_mean), ("epsilon_stddev", self.epsilon_stddev)):
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not (self.reparam_weight >= 0 and math.isfinite(self.reparam_weight)):
            raise ValueError(f"reparam_weight must be a finite number >= 0, got {self.reparam_weight!r}")
        if self.reparam_weight > 0 and not (self.objectives and self.objectives[0].name == "task"):
            raise ValueError(f"reparam_weight={self.reparam_weight!r} needs the task objective (epsilon set), "
                             f"got objectives {[o.name for o in self.objectives]}")  # fmt: skip
        scale = self.reward_scale
        if scale == "auto":
            critic_type = (self.policy_kwargs or {}).get("critic_type", "categorical")
            if critic_type != "scalar":
                raise ValueError(
                    "reward_scale='auto' changes the rewards' scale as the buffer fills: it needs a scalar critic "
                    f"(policy_kwargs critic_type='scalar'), got critic_type={critic_type!r} (its support v_min/v_max "
                    "is fixed in reward units; pass a float reward_scale and scale v_min/v_max with it)"
                )
        elif scale is not None and not (
            isinstance(scale, (int, float)) and not isinstance(scale, bool) and scale > 0 and math.isfinite(scale)
        ):
            raise ValueError(f"reward_scale must be None, 'auto' or a finite number > 0, got {scale!r}")
        if self.bootstrap_policy not in BOOTSTRAP_POLICIES:
            raise ValueError(f"bootstrap_policy must be one of {BOOTSTRAP_POLICIES}, got {self.bootstrap_policy!r}")
        if self.trust_region_policy not in TRUST_REGION_POLICIES:
            raise ValueError(f"trust_region_policy must be one of {TRUST_REGION_POLICIES}, got {self.trust_region_policy!r}")
        if isinstance(self.compile, bool):
            self.compile = "update" if self.compile else "none"
        if self.compile not in COMPILE_MODES:
            raise ValueError(f"compile must be one of {COMPILE_MODES} (or a bool), got {self.compile!r}")
        if self.warmup_actions not in WARMUP_ACTIONS:
            raise ValueError(f"warmup_actions must be one of {WARMUP_ACTIONS}, got {self.warmup_actions!r}")
        check_critic_and_duals(self.v_min, self.v_max, self.n_atoms, self.init_temperature)
        if self.target_update_period < 1:
            raise ValueError(f"target_update_period must be >= 1, got {self.target_update_period}")
        if any(o.learned for o in self.objectives) and not (0.0 < self.teacher_epsilon_max < math.log(self.n_action_samples)):
            raise ValueError(f"policy_kwargs epsilon_max (the learned teacher bounds' upper end) must lie in (0, log N) = "
                             f"(0, {math.log(self.n_action_samples):.3f}), got {self.teacher_epsilon_max!r}")  # fmt: skip
        if not (0.0 < self.tau <= 1.0):
            raise ValueError(f"tau must lie in (0, 1] (1 = hard copies), got {self.tau!r}")
        if isinstance(self.observation_space, spaces.Dict) and self.n_steps > 1:
            raise ValueError(
                f"n_steps={self.n_steps}: SB3's replay buffers support n-step returns only for Box observations; use n_steps=1"
            )
        if self.n_vector_rewards and isinstance(self.observation_space, spaces.Dict):
            raise ValueError("vector-reward objectives need a Box observation space")

    def _extra_policy_kwargs(self) -> dict[str, Any]:
        """Policy keywords a subclass adds to MOMPO's (:class:`~mompo_sb3.SACWithTeachers`: its entropy
        coefficient); none for MOMPO."""
        return {}

    def _check_saved_algorithm(self) -> None:
        """A model saved by MOMPO's former SAC task step (``entropy_coef``/``task_fit=False``, before
        :class:`~mompo_sb3.SACWithTeachers`) is that class's: refuse it here, naming where it loads."""
        sac_step = getattr(self, "entropy_coef", None) is not None or getattr(self, "task_fit", True) is False
        if sac_step and type(self) is MOMPO:
            raise ValueError(
                "this model was saved by MOMPO with SAC's task step (entropy_coef="
                f"{getattr(self, 'entropy_coef', None)!r}, task_fit={getattr(self, 'task_fit', True)!r}), which is now its "
                "own class: load it with mompo_sb3.SACWithTeachers.load(path) (Teacher.load reads its policy as before)"
            )

    def _learned_indices(self) -> list[int]:
        return [k for k, o in enumerate(self.objectives) if o.learned]

    @property
    def reward_objectives(self) -> list[RewardObjective]:
        return [o for o in self.objectives if isinstance(o, RewardObjective)]

    @property
    def value_objectives(self) -> list[ValueObjective]:
        return [o for o in self.objectives if isinstance(o, ValueObjective)]

    @property
    def n_vector_rewards(self) -> int:
        return max((o.reward_index for o in self.reward_objectives), default=0)

    def _setup_model(self) -> None:
        self._check_saved_algorithm()
        if "compile_update" in self.__dict__ or "compile_target" in self.__dict__:  # saved before ``compile``
            update_, target_ = self.__dict__.pop("compile_update", False), self.__dict__.pop("compile_target", True)
            self.compile = "update" if update_ else "target" if target_ else "none"
        self._validate()
        # Models saved before the "auto" option hold only the effective flags: those are their requests.
        for name in ("bf16_target", "bf16_critic"):
            request = getattr(self, f"{name}_request", getattr(self, name))
            setattr(self, f"{name}_request", request)
            setattr(self, name, runtime.resolve_bf16(request, self.device, name))
        if runtime.CPU_SETTINGS.tune_allocator:
            runtime.tune_allocator()
        if self.n_vector_rewards and self.replay_buffer_class is None:
            self.replay_buffer_class = MultiRewardReplayBuffer
            self.replay_buffer_kwargs = {
                **self.replay_buffer_kwargs,
                "n_vector_rewards": self.n_vector_rewards,
                "n_steps": self.n_steps,
                "gamma": self.gamma,
            }
        for objective in self.value_objectives:
            if isinstance(objective, TeacherObjective):
                objective.bind(self.observation_space, self.action_space)  # type: ignore[arg-type]  # Box, checked by SB3
                objective.pre_tanh = True  # a squashed teacher's Gaussian before its tanh, for any learner
        self.policy_kwargs.update(
            n_learned_epsilons=len(self._learned_indices()),
            epsilon_max=self.teacher_epsilon_max,
            n_reward_heads=len(self.reward_objectives),
            n_objectives=len(self.objectives),
            n_atoms=self.n_atoms,
            v_min=self.v_min,
            v_max=self.v_max,
            init_temperature=self.init_temperature,
            dual_learning_rate=self.dual_learning_rate,
        )
        self.policy_kwargs.update(self._extra_policy_kwargs())
        with warnings.catch_warnings():
            if "n_steps" in self.replay_buffer_kwargs:  # a loaded model: its buffer class already has them
                warnings.filterwarnings("ignore", message=r"`n_steps=\d+` is ignored")
            super()._setup_model()
        self._create_aliases()
        # Filled by save() and read back by load(); kept as tensors for weights_only loading.
        self.rng_state_torch = th.zeros(0, dtype=th.uint8)
        self.rng_state_numpy = th.zeros(0, dtype=th.int64)
        for objective in self.value_objectives:
            objective.to(self.device)
        self._low_precision_target = None  # built at the first update (after any load)
        self._reward_scale_cache = None  # "auto": read from the buffer at the first update (after any load)
        self._update = None  # the update's functions, built at the first update (after any load)

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target
        # One pass over the online/target pairs: their running statistics (BatchNorm), copied at target updates as
        # SAC and TD3 do, and every parameter pair, in order, for the foreach target update (gathered once here,
        # not per update; loading and .to() keep the parameter objects).
        self._batch_norm_stats = []
        online_params: list[th.Tensor] = []
        target_params: list[th.Tensor] = []
        for online, target in self.policy.online_target_pairs():
            online_stats = get_parameters_by_name(online, ["running_"])
            if online_stats:
                self._batch_norm_stats.append((online_stats, get_parameters_by_name(target, ["running_"])))
            online_list, target_list = list(online.parameters()), list(target.parameters())
            if len(online_list) != len(target_list):
                raise ValueError(
                    f"target network {type(target).__name__} has {len(target_list)} parameters, its online network "
                    f"{len(online_list)}: they must match one to one"
                )
            online_params += online_list
            target_params += target_list
        self._target_update_params = (online_params, target_params)

    # ------------------------------------------------------------------ training
    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        stats: list[dict[str, th.Tensor]] = []
        flushing = runtime.CPU_SETTINGS.flush_denormal and th.set_flush_denormal(True)
        try:
            auto_scale = getattr(self, "reward_scale", None) == "auto"
            scale = None if auto_scale else self.reward_scales()  # a fixed multiplier: one tensor per call
            for _ in range(gradient_steps):
                replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
                if auto_scale:
                    if self._reward_scale_cache is None or self._n_updates % REWARD_SCALE_PERIOD == 0:
                        self._refresh_reward_scales()
                    scale = self._reward_scale_cache
                if scale is not None:
                    replay_data = replay_data._replace(rewards=replay_data.rewards * scale)
                stats.append(self._gradient_step(replay_data))
                if scale is not None:
                    stats[-1]["reward_scale"] = scale.reshape(-1)[0]
                self._n_updates += 1
                if self._n_updates % self.target_update_period == 0:
                    self._update_targets()
        finally:
            if flushing:
                th.set_flush_denormal(False)
        if stats:
            self._record({name: th.stack([s[name] for s in stats]).mean(dim=0) for name in stats[0]})

    def reward_scales(self) -> th.Tensor | None:
        """The multiplier of each reward column (``reward_scale``), [C] on the device, or None: divide the
        critics' values by it for reward units. With ``"auto"``: the one the critics' values are in (the last
        read of the buffer; before any update, the buffer's mean as it is now)."""
        setting = getattr(self, "reward_scale", None)  # zips saved before the option load without it
        if setting is None:
            return None
        if setting != "auto":  # a fixed multiplier
            return th.tensor([float(setting)], device=self.device)
        cached = getattr(self, "_reward_scale_cache", None)
        if cached is not None:
            return cached
        values = getattr(self, "_reward_scale_values", None)  # loaded: the units the saved critics are in
        if values is None:
            values = self._buffer_reward_scales()
        return th.as_tensor(values, dtype=th.float32, device=self.device)

    def _buffer_reward_scales(self) -> np.ndarray:
        """1 / max(mean |r|, floor) per reward column of the replay buffer, [C] float64 (1 while it is empty)."""
        buffer = self.replay_buffer
        filled = buffer.buffer_size if buffer.full else buffer.pos  # type: ignore[union-attr]
        rewards = buffer.rewards[:filled].reshape(filled * buffer.n_envs, -1)  # type: ignore[union-attr]
        mean_abs = np.abs(rewards, dtype=np.float64).mean(axis=0) if filled else np.ones(rewards.shape[1])
        return 1.0 / np.maximum(mean_abs, REWARD_SCALE_FLOOR)

    def _refresh_reward_scales(self) -> None:
        """``reward_scale="auto"``: read the buffer's scales again and move everything in the critics' units to
        them, so that no value changes in reward units (MR.Q converts its target network's values from the old
        scale to the new one for the same reason): each reward head's outputs, online and target, its
        temperature, and an entropy coefficient (SACWithTeachers', the task's units) are multiplied by new / old. Without
        it the critic would carry the old scale's values into its bootstrap for ~1 / (1 - gamma) target periods."""
        scales = self._buffer_reward_scales()
        previous = getattr(self, "_reward_scale_values", None)
        if previous is not None and np.shape(previous) == scales.shape and not np.array_equal(previous, scales):
            ratio = scales / np.asarray(previous, dtype=np.float64)
            heads = [o.reward_index for o in self.reward_objectives]
            temperatures = [ratio[o.reward_index] if isinstance(o, RewardObjective) else 1.0 for o in self.objectives]
            self.policy.rescale_values(
                th.as_tensor(ratio[heads], dtype=th.float32, device=self.device),
                th.as_tensor(temperatures, dtype=th.float32, device=self.device),
            )
            if self._low_precision_target is not None:
                self._low_precision_target.refresh()
        self._reward_scale_values = scales
        self._reward_scale_cache = th.as_tensor(scales, dtype=th.float32, device=self.device)

    def _update_targets(self) -> None:
        """Hard copy (``tau >= 1``) or Polyak average of every online/target pair, as one foreach call
        over all their parameters (SB3's ``polyak_update`` launches two kernels per tensor); running
        statistics are copied. ``benchmarks/update_phases.py`` times it (``target update``)."""
        online_params, target_params = self._target_update_params
        with th.no_grad():
            if target_params:
                if self.tau >= 1.0:
                    th._foreach_copy_(target_params, online_params)
                else:  # target <- target + tau * (online - target) = (1 - tau) target + tau online
                    th._foreach_lerp_(target_params, online_params, self.tau)
            for online_stats, target_stats in self._batch_norm_stats:
                polyak_update(online_stats, target_stats, 1.0)
        if self._low_precision_target is not None:
            self._low_precision_target.refresh()

    def set_parameters(self, *args, **kwargs) -> None:
        super().set_parameters(*args, **kwargs)
        snapshot = getattr(self, "_low_precision_target", None)
        if snapshot is not None:
            snapshot.refresh()

    def _low_precision_critic(self) -> LowPrecisionCritic | AutocastCritic:
        """The bf16 evaluation of the target critic, built at the first update (after any load)."""
        if self._low_precision_target is None:
            # Compiled on its own unless compile="update" compiles it into the whole target pass.
            compile = self.compile == "target"
            self._low_precision_target = low_precision_critic(self.critic_target, self.policy.torso, compile=compile)
        return self._low_precision_target

    def _update_config(self) -> update.UpdateConfig:
        """The update's constants, from the objectives and the current options."""
        learned = self._learned_indices()
        device = self.device
        return update.UpdateConfig(
            epsilons=th.tensor([o.kl_bound for o in self.objectives], dtype=th.float32, device=device),
            fixed_index=th.tensor([k for k in range(len(self.objectives)) if k not in learned], device=device),
            learned_index=th.tensor(learned, dtype=th.long, device=device),
            reward_columns=th.tensor([o.reward_index for o in self.reward_objectives], device=device),
            n_objectives=len(self.objectives),
            n_action_samples=self.n_action_samples,
            epsilon_mean=self.epsilon_mean,
            epsilon_stddev=self.epsilon_stddev,
            bf16_critic=self.bf16_critic,
            device_type=device.type,
            reparam_weight=getattr(self, "reparam_weight", 0.0),  # zips saved before the option lack it
            online_bootstrap=getattr(self, "bootstrap_policy", "target") == "online",  # ditto
            trust_target=getattr(self, "trust_region_policy", "sampling") == "target",  # ditto
        )

    def _update_functions(self) -> UpdateFunctions:
        """The update's functions, built once at the first update (so after any load or change of the
        options): ``torch.compile``d with ``compile="update"`` (the losses with their backward)."""
        if self._update is None:
            policy, config = self.policy, self._update_config()
            critic_samples = self._low_precision_critic() if self.bf16_target else self.critic_target.forward_samples

            def distributions(next_observations, rewards, discounts, noise) -> update.TargetPass:
                return update.target_distributions(
                    policy, critic_samples, next_observations, rewards, discounts, noise,
                    online_bootstrap=config.online_bootstrap,
                    trust_target=config.trust_target,
                )  # fmt: skip

            def losses(observations, actions, next_observations, target):
                return update.update_losses(policy, observations, actions, next_observations, target, config)

            compiled_distributions = compiled_losses = None
            if self.compile == "update":
                compiled_distributions = runtime.CompiledOrEager(distributions, "the target pass")
                if config.has_learned_bounds:
                    warnings.warn("compile='update': the learned-epsilon E-step (a bisection) runs eager", stacklevel=4)
                else:
                    compiled_losses = runtime.CompiledOrEager(losses, "the update")
            self._update = UpdateFunctions(config, compiled_distributions or distributions, compiled_losses or losses,
                                           distributions, losses)  # fmt: skip
        return self._update

    def _target_pass(self, data: ReplayBufferSamples) -> update.TargetPass:
        functions = self._update_functions()
        return update.target_pass(functions.distributions, self.value_objectives, data, functions.config, self.gamma)

    def _gradient_step(self, data: ReplayBufferSamples) -> dict[str, th.Tensor]:
        """One MO-MPO update; returns its losses and statistics by name (no gradient)."""
        policy = self.policy
        target = self._target_pass(data)
        losses, stats = self._update_functions().losses(data.observations, data.actions, data.next_observations, target)
        optimizers = (self.actor.optimizer, self.critic.optimizer, policy.dual_optimizer)
        for optimizer in optimizers:
            optimizer.zero_grad(set_to_none=True)
        stacked = losses.stacked()
        stacked.sum().backward()
        actor_norm = th.nn.utils.clip_grad_norm_(
            self.actor.optimizer.param_groups[0]["params"], self.max_grad_norm, foreach=True
        )
        critic_norm = th.nn.utils.clip_grad_norm_(
            self.critic.optimizer.param_groups[0]["params"], self.max_grad_norm, foreach=True
        )
        stacked = stacked.detach()
        checks = th.cat([stacked, actor_norm.reshape(1), critic_norm.reshape(1)])
        if not bool(th.isfinite(checks).all()):
            self._raise_non_finite(checks)
        for optimizer in optimizers:
            optimizer.step()
        with th.no_grad():
            for parameter in policy.duals.parameters():
                parameter.clamp_(min=DUAL_PARAMETER_FLOOR)
        named = dict(zip(update.Losses._fields, stacked.unbind(), strict=True))  # every loss is logged
        return {**named, **stats}

    _CHECK_NAMES = (*update.Losses._fields, "policy gradient norm", "critic gradient norm")

    def _raise_non_finite(self, checks: th.Tensor) -> None:
        bad = [
            f"{name}={value}"
            for name, value in zip(self._CHECK_NAMES, checks.tolist(), strict=True)
            if not math.isfinite(value)
        ]
        raise NonFiniteError(
            f"MOMPO update {self._n_updates}: non-finite {', '.join(bad)}; training stopped before any parameter "
            "was changed. Check the rewards and observations for NaN/inf (VecCheckNan helps), v_min/v_max, and "
            "the value objectives' Q."
        )

    def _record(self, stats: dict[str, th.Tensor]) -> None:
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        names = [o.name for o in self.objectives]
        learned = [self.objectives[k].name for k in self._learned_indices()]
        for name, value in update.stat_names(stats, names, learned):
            self.logger.record(f"train/{name}", value)

    # ------------------------------------------------------------------ SB3 plumbing
    def _store_transition(self, replay_buffer, buffer_action, new_obs, reward, dones, infos) -> None:
        """SB3's, then the observation statistics (``normalize_observations``) take the new observations."""
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        normalizer = self.policy.obs_normalizer
        if normalizer is not None:
            normalizer.update(new_obs)

    @classmethod
    def preset(cls: type[SelfMOMPO], name: str, policy: str | type[MOMPOPolicy], env: GymEnv | str,
               env_kwargs: dict[str, Any] | None = None, **overrides: Any) -> SelfMOMPO:  # fmt: skip
        """This class built from a named configuration (:data:`mompo_sb3.presets.PRESETS`) of this class.

        ``overrides`` replace the preset's keyword arguments (``policy_kwargs`` is merged key by
        key). If ``env`` is a suite id (``mompo/...``), it is made with the preset's env options
        (e.g. ``action_repeat``) updated by ``env_kwargs``; otherwise ``env_kwargs`` is refused.
        A preset of another class is refused, naming it (:func:`mompo_sb3.presets.make` builds either).
        """
        from mompo_sb3.presets import build_preset_kwargs, get_preset

        algorithm = get_preset(name).algorithm
        if algorithm != cls.__name__:
            raise ValueError(f"preset {name!r} is {algorithm}'s, not {cls.__name__}'s: use {algorithm}.preset({name!r}, "
                             f"...) or mompo_sb3.presets.make({name!r}, ...)")  # fmt: skip
        kwargs, env = build_preset_kwargs(name, env, env_kwargs, overrides)
        return cls(policy, env, **kwargs)

    def learn(
        self: SelfMOMPO,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "MOMPO",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfMOMPO:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        # warmup_actions="policy": the warm-up (no training before learning_starts) acts with the policy
        if self.warmup_actions == "policy":  # (__init__ sets it, also for a zip saved before it existed)
            learning_starts = 0
        return super()._sample_action(learning_starts, action_noise, n_envs)

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "actor",
            "critic",
            "critic_target",
            "_low_precision_target",
            "_update",
            "_batch_norm_stats",
            "_reward_scale_cache",
            "_target_update_params",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts = ["policy", "actor.optimizer", "critic.optimizer", "policy.dual_optimizer"]
        return state_dicts, ["rng_state_torch", "rng_state_numpy"]

    def save(self, path, exclude=None, include=None) -> None:
        """Save as SB3 does, plus torch's and numpy's global RNG states so that a loaded model
        (with its replay buffer) continues exactly as an uninterrupted run."""
        self.rng_state_torch = th.get_rng_state()
        kind, keys, pos, has_gauss, cached = np.random.get_state(legacy=True)
        self.rng_state_numpy = th.tensor(np.concatenate([np.asarray(keys, dtype=np.int64), [pos, has_gauss]]), dtype=th.int64)
        self._rng_cached_gaussian = float(cached)
        super().save(path, exclude=exclude, include=include)

    @classmethod
    def load(cls, path, env=None, device="auto", custom_objects=None, print_system_info=False, force_reset=True, **kwargs):
        if "bf16" in kwargs:  # a new request (as the constructor's ``bf16``), resolved for this device
            for part, request in runtime.bf16_requests(kwargs.pop("bf16")).items():
                kwargs[f"bf16_{part}_request"] = request
        for name in ("bf16_target", "bf16_critic"):  # the same, one part at a time
            if name in kwargs:
                kwargs[f"{name}_request"] = runtime.check_bf16_option(kwargs.pop(name), name)
        if isinstance(env, str):  # an env id, as the constructor takes (SB3's load wants an env)
            from stable_baselines3.common.env_util import make_vec_env

            _register_suite_ids(env)
            env = make_vec_env(env, n_envs=1)
        model = super().load(
            path, env=env, device=device, custom_objects=custom_objects, print_system_info=print_system_info,
            force_reset=force_reset, **kwargs,
        )  # fmt: skip
        model._restore_rng_state()
        return model

    def teacher_epsilons(self, observation: np.ndarray) -> np.ndarray:
        """The agent-chosen teacher bounds epsilon_i(o) for observations [B, ...] -> [B, n_teachers]."""
        obs_tensor, _ = self.policy.obs_to_tensor(observation)
        with th.no_grad():
            return self.policy.teacher_epsilons(obs_tensor).cpu().numpy()

    def _restore_rng_state(self) -> None:
        torch_state = getattr(self, "rng_state_torch", None)
        numpy_state = getattr(self, "rng_state_numpy", None)
        if torch_state is not None:
            th.set_rng_state(torch_state.to(th.uint8).cpu())
            del self.rng_state_torch
        if numpy_state is not None:
            values = numpy_state.cpu().numpy()
            np.random.set_state(
                (
                    "MT19937",
                    values[:-2].astype(np.uint32),
                    int(values[-2]),
                    int(values[-1]),
                    getattr(self, "_rng_cached_gaussian", 0.0),
                )
            )
            del self.rng_state_numpy
