"""Named configurations: the paper's MOMPO, and one per job on the humanoid.

``MOMPO.preset(NAME, "MlpPolicy", "mompo/humanoid-stand-v0")`` (or the preset's own class,
``SACWithTeachers.preset(...)``, or :func:`make` for either) builds the agent and its environment in one
word; any keyword argument passed beside it wins over the preset's (``policy_kwargs`` merges key by
key), and a suite id is made with the preset's env options (``action_repeat``).

| preset | class | for | what it is |
|---|---|---|---|
| ``paper`` | ``MOMPO`` | the paper's experiments | MOMPO's defaults: the paper's appendix |
| ``humanoid-teachers`` | ``MOMPO`` | composing teachers on the humanoid (the humanoid figures' agent) | MO-MPO's own step: every objective, the task's included, through its E-step with its own bound (a pathwise term inside the task's share), trust regions against the Polyak target policy, no entropy term, teachers in the paper's KL form (``teacher_objective="log_ratio"``); on ``humanoid-sac``'s networks and budget |
| ``humanoid-sac`` | ``SACWithTeachers`` | learning the humanoid from scratch on two CPU cores | SAC's update (two scalar critics on a SimBa-style residual encoder, learned entropy; rewards scaled by the buffer's mean), teachers through MO-MPO's E-step and weighted fit; action repeat 2, one update per agent step, fp32 |

What each reaches, with its command and interval: RESULTS.md (rows of the humanoid); what each lever does:
``docs/humanoid.md``; the update's cost: ``docs/benchmarks.md``. The humanoid presets keep fp32 critics: with
bf16 critics the humanoid stayed at the reward floor.

Earlier names (``small-budget``, ``small-budget-sac``, ``small-budget-simba*``) are retired and warn once
(``FutureWarning``), naming the preset to use instead (:data:`RETIRED_PRESETS`). ``small-budget`` still builds
the MOMPO it named; the ``small-budget-sac*`` names named MOMPO with SAC's task step, which is
:class:`~mompo_sb3.SACWithTeachers` now, and build that class with the networks and budget they named.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from mompo_sb3.runtime import FAST_OPTIONS, bf16_requests

if TYPE_CHECKING:
    from mompo_sb3.mompo import MOMPO


@dataclass(frozen=True)
class Preset:
    """A named MOMPO configuration.

    :param kwargs: MOMPO keyword arguments (``policy_kwargs`` among them).
    :param env_kwargs: options of the suite's environments (``mompo/...`` ids) the preset expects.
    :param fit_support: set the critic's support (``policy_kwargs`` ``v_min=0, v_max=action_repeat / (1 - gamma)``)
        from the suite's rewards in [0, 1] per control step (other envs must be given ``v_min``/``v_max``).
    :param algorithm: the class whose keyword arguments ``kwargs`` are.
    """

    name: str
    description: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    fit_support: bool = False
    algorithm: str = "MOMPO"  # the class it builds: "MOMPO" or "SACWithTeachers"

    def algorithm_class(self) -> type[MOMPO]:
        """The class it builds (SACWithTeachers subclasses MOMPO)."""
        import mompo_sb3

        return getattr(mompo_sb3, self.algorithm)


_SMALL_BUDGET_KWARGS: dict[str, Any] = {
    "policy_kwargs": {
        "normalize_observations": True,
        "atom_spacing": "symlog",
        "critic_encoder": {"width": 256, "blocks": 2, "expansion": 4},
        "net_arch": {"pi": [256, 256, 256], "qf": [256]},
        "n_atoms": 101,
    },
    "train_freq": 2,
    "gradient_steps": 1,
    "learning_starts": 5000,
    **FAST_OPTIONS,
}
#: SAC's update, over ``small-budget`` (``small-budget-sac``): written as the keywords of MOMPO's former SAC task
#: step, which :func:`sac_kwargs` turns into SACWithTeachers'
SAC_UPDATE_KWARGS: dict[str, Any] = {
    "learning_rate": 3e-4,
    "n_steps": 1,
    "tau": 0.005,
    "target_update_period": 1,
    "action_penalty_epsilon": None,
    "epsilon_mean": 1.0,
    "epsilon_stddev": 1.0,
    "reparam_weight": 1.0,
    "entropy_coef": "auto",
    "soft_target": True,
    "task_fit": False,
    "bootstrap_policy": "online",
    "n_action_samples": 2,
    "policy_kwargs": {
        "squash_actions": True,
        "n_critics": 2,
        "normalize_observations": False,
        "critic_encoder": None,
        "critic_type": "scalar",
        "torso": "relu",
        "actor_heads": "sac",
        "net_arch": {"pi": [256, 256], "qf": [256, 256]},
    },
}


def on_top(base: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``extra``'s settings winning, ``policy_kwargs`` merged key by key."""
    return {**base, **extra, "policy_kwargs": {**base.get("policy_kwargs", {}), **extra.get("policy_kwargs", {})}}


_DEFINITIONS: dict[str, Preset] = {
    "paper": Preset("paper", "The paper's settings (MOMPO's defaults)."),
    "small-budget": Preset(
        "small-budget",
        "Humanoid on two CPU cores: normalised observations, a state-encoding residual critic with a fitted "
        "support, one update per 2 agent steps, action repeat 2, the fast (bf16 where native, compiled) update.",
        kwargs=_SMALL_BUDGET_KWARGS,
        env_kwargs={"action_repeat": 2},
        fit_support=True,
    ),
    "small-budget-sac": Preset(
        "small-budget-sac",
        "small-budget's update budget and action repeat with SAC's critic, networks, bootstrap and task step inside "
        "MOMPO (two scalar ReLU critics, the pathwise soft step alone, learned entropy); teachers keep MO-MPO's fit.",
        kwargs=on_top(_SMALL_BUDGET_KWARGS, SAC_UPDATE_KWARGS),
        env_kwargs={"action_repeat": 2},
    ),
}
#: observation normalisation and SimBa's critic, over ``small-budget-sac`` (``small-budget-simba``)
SIMBA_KWARGS: dict[str, Any] = {
    "policy_kwargs": {
        "normalize_observations": True,
        "critic_encoder": {"width": 256, "blocks": 1, "expansion": 2, "action_input": "encoder"},
        "net_arch": {"pi": [256, 256], "qf": [256]},
    },
    "bf16": False,
}


def _add_preset_on(base: str, name: str, description: str, extra: Mapping[str, Any]) -> Preset:
    """Register ``name``: the preset ``base`` with ``extra``'s settings winning (:func:`on_top`), its env options kept."""
    base_preset = _DEFINITIONS[base]
    preset = Preset(name, description, kwargs=on_top(base_preset.kwargs, extra), env_kwargs=base_preset.env_kwargs)
    _DEFINITIONS[name] = preset
    return preset


_add_preset_on(
    "small-budget-sac",
    "small-budget-simba",
    "small-budget-sac with observation normalisation and SimBa's critic (the observation and the action through one "
    "residual LayerNorm block, width 256), fp32: the shipped humanoid-stand teacher's configuration.",
    SIMBA_KWARGS,
)
#: a narrower SimBa critic at one update per agent step, over ``small-budget-simba``
NARROW_SIMBA_KWARGS: dict[str, Any] = {
    "policy_kwargs": {
        "critic_encoder": {"width": 128, "blocks": 1, "expansion": 4, "action_input": "encoder"},
        "net_arch": {"pi": [256, 256], "qf": [128]},
    },
    "train_freq": 1,
}
_add_preset_on(
    "small-budget-simba",
    "small-budget-simba-narrow",
    "small-budget-simba with a narrower SimBa critic (the block at width 128, expansion 4, a 128 head: about SAC's "
    "256x256 critics' work) and one update per agent step (0.5 per control step): the stand teacher's configuration.",
    NARROW_SIMBA_KWARGS,
)
#: SimBa's block at expansion 2, over ``small-budget-simba-narrow``
NARROW_E2_KWARGS: dict[str, Any] = {
    "policy_kwargs": {"critic_encoder": {**NARROW_SIMBA_KWARGS["policy_kwargs"]["critic_encoder"], "expansion": 2}},
}
_add_preset_on(
    "small-budget-simba-narrow",
    "small-budget-simba-narrow-e2",
    "small-budget-simba-narrow with the residual block's expansion 2 (128 -> 256 -> 128): SAC's 256x256 critics' "
    "matrix-product work and about SAC's update time.",
    NARROW_E2_KWARGS,
)
#: reward scaling, over ``small-budget-simba-narrow-e2``
REWARD_SCALE_KWARGS: dict[str, Any] = {"reward_scale": "auto"}
_add_preset_on(
    "small-budget-simba-narrow-e2",
    "small-budget-simba-narrow-e2-rscale",
    "small-budget-simba-narrow-e2 with reward_scale='auto' (the critics learn the return divided by the stored rewards' "
    "mean absolute value, at most 100x): the configuration for learning the humanoid from scratch.",
    REWARD_SCALE_KWARGS,
)

#: MOMPO keywords of the former SAC task step -> SACWithTeachers' names for them
_SAC_NAMES = {"entropy_coef": "ent_coef", "target_update_period": "target_update_interval"}
#: MOMPO keywords without a part in SAC's update (its task objective has no E-step, bound, trust region or
#: categorical support; its critics run eager and fp32 unless ``bf16_critic``)
_MOMPO_ONLY = ("epsilon", "epsilon_mean", "epsilon_stddev", "reparam_weight", "soft_target", "task_fit",
               "bootstrap_policy", "trust_region_policy", "action_penalty_epsilon", "compile")  # fmt: skip
#: policy keywords without a part in SAC's scalar critics (the categorical support)
_MOMPO_ONLY_POLICY = ("atom_spacing", "n_atoms", "v_min", "v_max")
#: the former SAC task step's options, which MOMPO no longer has
_SAC_STEP_OPTIONS = ("entropy_coef", "target_entropy", "soft_target", "task_fit")


def sac_kwargs(former: Mapping[str, Any]) -> dict[str, Any]:
    """SACWithTeachers' keyword arguments for a configuration written for MOMPO's former SAC task step
    (``entropy_coef``, ``task_fit=False``, ...): the same networks, budget, replay and reward scaling, with the
    gradient clipping at MOMPO's default (40) where it gave none."""
    kwargs = {_SAC_NAMES.get(k, k): v for k, v in former.items()
              if k not in _MOMPO_ONLY and k not in ("policy_kwargs", "bf16")}  # fmt: skip
    if "bf16" in former:  # SAC's critics are its only bf16 part
        kwargs["bf16_critic"] = bf16_requests(former["bf16"])["critic"]
    kwargs.setdefault("max_grad_norm", 40.0)
    kwargs["policy_kwargs"] = {k: v for k, v in former.get("policy_kwargs", {}).items() if k not in _MOMPO_ONLY_POLICY}
    return kwargs


#: MO-MPO's own step on the humanoid, over ``humanoid-sac``'s networks and budget (``humanoid-teachers``): the task
#: objective in the E-step's weighted fit with its own bound, the pathwise term inside that step (its share set
#: by the task's temperature), no entropy term, E-step samples of the current policy with the trust regions bounding
#: the KL from the Polyak target policy, 8 action samples, and the teachers' objective in the paper's KL form
#: (``log_ratio``: with ``log_prob`` the student narrowed and its mean's trust region stopped holding late in the
#: stand figure's trials; docs/humanoid.md).
MOMPO_STEP_KWARGS: dict[str, Any] = {
    "reparam_weight": 1.0,
    "bootstrap_policy": "online",
    "trust_region_policy": "target",
    "epsilon_mean": 0.05,
    "epsilon_stddev": 1e-3,
    "n_action_samples": 8,
    "teacher_objective": "log_ratio",
}
_HUMANOID_SAC_FORMER = _DEFINITIONS["small-budget-simba-narrow-e2-rscale"]
_HUMANOID_TEACHERS_KWARGS = on_top(
    {k: v for k, v in _HUMANOID_SAC_FORMER.kwargs.items() if k not in _SAC_STEP_OPTIONS}, MOMPO_STEP_KWARGS
)
# The former SAC-step names build SACWithTeachers from here on.
for _name in ("small-budget-sac", "small-budget-simba", "small-budget-simba-narrow", "small-budget-simba-narrow-e2",
              "small-budget-simba-narrow-e2-rscale"):  # fmt: skip
    _former = _DEFINITIONS[_name]
    _DEFINITIONS[_name] = Preset(_name, _former.description, kwargs=sac_kwargs(_former.kwargs),
                                 env_kwargs=_former.env_kwargs, algorithm="SACWithTeachers")  # fmt: skip
_DEFINITIONS["humanoid-sac"] = Preset(
    "humanoid-sac",
    "Learning the humanoid from scratch: SACWithTeachers (SAC's update: two scalar critics on a SimBa-style residual "
    "encoder of width 128, learned entropy, rewards scaled by the buffer's mean absolute reward; teachers through "
    "MO-MPO's E-step), action repeat 2, one update per agent step.",
    kwargs=_DEFINITIONS["small-budget-simba-narrow-e2-rscale"].kwargs,
    env_kwargs=_HUMANOID_SAC_FORMER.env_kwargs,
    algorithm="SACWithTeachers",
)
_DEFINITIONS["humanoid-teachers"] = Preset(
    "humanoid-teachers",
    "MO-MPO composing teachers on the humanoid: every objective (the task's included) through its own E-step and "
    "bound, the M-step's trust regions against the Polyak target policy, a pathwise task term inside the step, "
    "teachers in the paper's KL form (log_ratio), on humanoid-sac's networks, critic and budget.",
    kwargs=_HUMANOID_TEACHERS_KWARGS,
    env_kwargs=_HUMANOID_SAC_FORMER.env_kwargs,
)

#: The presets to choose from.
PRESETS: dict[str, Preset] = {name: _DEFINITIONS[name] for name in ("paper", "humanoid-teachers", "humanoid-sac")}
#: Retired names -> (the configuration each named, the preset to use instead). ``small-budget-simba-narrow-e2-rscale``
#: is ``humanoid-sac`` itself; the others trained the shipped teachers or are steps of the search that led to it
#: (docs/humanoid.md).
RETIRED_PRESETS: dict[str, tuple[Preset, str]] = {
    "small-budget": (_DEFINITIONS["small-budget"], "humanoid-teachers"),
    **{
        name: (_DEFINITIONS[name], "humanoid-sac")
        for name in (
            "small-budget-sac",
            "small-budget-simba",
            "small-budget-simba-narrow",
            "small-budget-simba-narrow-e2",
            "small-budget-simba-narrow-e2-rscale",
        )
    },
}
_WARNED: set[str] = set()


def get_preset(name: str) -> Preset:
    """The preset of that name; a retired name warns once (``FutureWarning``) and gives the configuration it named."""
    if isinstance(name, str) and name in RETIRED_PRESETS:
        preset, instead = RETIRED_PRESETS[name]
        if name not in _WARNED:
            _WARNED.add(name)
            same = preset.kwargs == PRESETS[instead].kwargs and preset.env_kwargs == PRESETS[instead].env_kwargs
            warnings.warn(
                f"MOMPO preset {name!r} is retired: it is {instead!r} under its old name" if same else
                f"MOMPO preset {name!r} is retired (kept to reproduce the runs that used it; it builds "
                f"{preset.algorithm}); use {instead!r}",
                FutureWarning, stacklevel=3,
            )  # fmt: skip
        return preset
    if not isinstance(name, str) or name not in PRESETS:
        raise ValueError(f"unknown MOMPO preset {name!r}; known presets: {sorted(PRESETS)}")
    return PRESETS[name]


def make(name: str, policy: Any, env: Any, env_kwargs: Mapping[str, Any] | None = None, **overrides: Any):
    """The agent of a preset, of the preset's own class (``MOMPO`` or ``SACWithTeachers``), with ``overrides``
    winning (``policy_kwargs`` merged) and a suite id made with the preset's env options."""
    options = None if env_kwargs is None else dict(env_kwargs)
    return get_preset(name).algorithm_class().preset(name, policy, env, env_kwargs=options, **overrides)


def preset_env_kwargs(name: str | None, env_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The suite env's keywords for a preset (``None``: no preset): the preset's env options, then
    ``env_kwargs`` winning. The one place they are merged (``MOMPO.preset``, experiment trials,
    ``mompo_teachers.train``)."""
    options = {} if name is None else dict(get_preset(name).env_kwargs)
    options.update(env_kwargs or {})
    return options


def build_preset_kwargs(name: str, env: Any, env_kwargs: Mapping[str, Any] | None, overrides: Mapping[str, Any]):
    """(MOMPO keyword arguments, env) for a preset, with ``overrides`` winning (policy_kwargs merged)."""
    preset = get_preset(name)
    kwargs = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in preset.kwargs.items()}
    overrides = dict(overrides)
    if "policy_kwargs" in overrides:
        kwargs["policy_kwargs"] = {**kwargs.get("policy_kwargs", {}), **(overrides.pop("policy_kwargs") or {})}
    kwargs.update(overrides)
    is_suite_id = isinstance(env, str) and env.startswith("mompo/")
    if is_suite_id:
        import gymnasium as gym

        import mompo_envs  # noqa: F401  (registers the ids)

        env = gym.make(env, **preset_env_kwargs(name, env_kwargs))
    elif env_kwargs:
        raise ValueError(
            f"env_kwargs={dict(env_kwargs)!r} apply to the suite's ids ('mompo/...') only; got env {env!r}: make the env yourself"
        )
    policy_kwargs = kwargs.setdefault("policy_kwargs", {}) if preset.fit_support else {}
    if preset.fit_support and not {"v_min", "v_max"} <= set(policy_kwargs):
        repeat = suite_action_repeat(env)
        if repeat is None:
            raise ValueError(
                f"preset {name!r} fits the critic support to the suite's rewards ([0, 1] per control step); for env {env!r} "
                "pass policy_kwargs v_min and v_max (about min and max reward / (1 - gamma))"
            )
        gamma = float(kwargs.get("gamma", 0.99))  # type: ignore[arg-type]
        policy_kwargs.setdefault("v_min", 0.0)
        policy_kwargs.setdefault("v_max", repeat / (1.0 - gamma))
    return kwargs, env


def suite_action_repeat(env: Any) -> int | None:
    """The action repeat of a suite env (a Gymnasium env or a VecEnv of them), None for other envs."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

    from mompo_envs import DmControlEnv

    if isinstance(env, DummyVecEnv):
        env = env.envs[0]
    elif isinstance(env, VecEnv):  # other VecEnvs: give policy_kwargs v_min/v_max
        return None
    unwrapped = getattr(env, "unwrapped", None)
    return int(unwrapped.action_repeat) if isinstance(unwrapped, DmControlEnv) else None


__all__ = [
    "PRESETS",
    "RETIRED_PRESETS",
    "MOMPO_STEP_KWARGS",
    "SAC_UPDATE_KWARGS",
    "SIMBA_KWARGS",
    "Preset",
    "build_preset_kwargs",
    "get_preset",
    "make",
    "sac_kwargs",
    "preset_env_kwargs",
    "suite_action_repeat",
]
