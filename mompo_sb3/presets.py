"""Named configurations of MOMPO: the paper's, and the configurations that learn the humanoid on a small budget.

``MOMPO.preset(NAME, "MlpPolicy", "mompo/humanoid-stand-v0")`` builds the agent and its environment in one
word; any keyword argument passed beside it wins over the preset's (``policy_kwargs`` merges key by key), and
a suite id is made with the preset's env options (``action_repeat``).

| preset | what it is | for |
|---|---|---|
| ``paper`` | MOMPO's defaults: the paper's appendix | the paper's experiments |
| ``small-budget`` | MO-MPO with the small-budget levers: observation normalisation, a state-encoding residual critic on a fitted symlog support, one update per 2 agent steps, action repeat 2, the fast options | the levers on their own (stays at random level on humanoid-stand) |
| ``small-budget-sac`` | that budget with SAC's critic, networks, bootstrap and task step inside MOMPO (two scalar ReLU critics, the pathwise soft step alone, learned entropy); teacher objectives keep MO-MPO's E-step and weighted fit | the first configuration to learn humanoid-stand here |
| ``small-budget-simba`` | ``small-budget-sac`` with observation normalisation and SimBa's critic (one residual LayerNorm block, the action at its input), fp32 | |
| ``small-budget-simba-narrow`` | SimBa's block at width 128 (expansion 4), one update per agent step | the shipped stand teacher's configuration |
| ``small-budget-simba-narrow-e2`` | the block at expansion 2: about SB3's SAC's update time | |
| ``small-budget-simba-narrow-e2-rscale`` | with ``reward_scale="auto"`` (the return in units of the buffer's mean absolute reward) | **learning humanoid-stand from scratch on two CPU cores** |

The SAC-step presets keep fp32 critics: with bf16 critics the humanoid stayed at the reward floor. What
each lever does and what it was measured to be worth, seed by seed: ``docs/humanoid.md``; the update's cost:
``docs/benchmarks.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from mompo_sb3.runtime import FAST_OPTIONS


@dataclass(frozen=True)
class Preset:
    """A named MOMPO configuration.

    :param kwargs: MOMPO keyword arguments (``policy_kwargs`` among them).
    :param env_kwargs: options of the suite's environments (``mompo/...`` ids) the preset expects.
    :param fit_support: set ``v_min=0, v_max=action_repeat / (1 - gamma)`` from the suite's
        rewards in [0, 1] per control step (other envs must be given ``v_min``/``v_max``).
    """

    name: str
    description: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    fit_support: bool = False


_SMALL_BUDGET_KWARGS: dict[str, Any] = {
    "policy_kwargs": {
        "normalize_observations": True,
        "atom_spacing": "symlog",
        "critic_encoder": {"width": 256, "blocks": 2, "expansion": 4},
        "net_arch": {"pi": [256, 256, 256], "qf": [256]},
    },
    "n_atoms": 101,
    "train_freq": 2,
    "gradient_steps": 1,
    "learning_starts": 5000,
    **FAST_OPTIONS,
}
#: SAC's update inside MOMPO, over ``small-budget`` (``small-budget-sac``)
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


PRESETS: dict[str, Preset] = {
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
    "bf16_target": False,
    "bf16_critic": False,
}


def _add_preset_on(base: str, name: str, description: str, extra: Mapping[str, Any]) -> Preset:
    """Register ``name``: the preset ``base`` with ``extra``'s settings winning (:func:`on_top`), its env options kept."""
    preset = Preset(name, description, kwargs=on_top(PRESETS[base].kwargs, extra), env_kwargs=PRESETS[base].env_kwargs)
    PRESETS[name] = preset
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


def get_preset(name: str) -> Preset:
    if not isinstance(name, str) or name not in PRESETS:
        raise ValueError(f"unknown MOMPO preset {name!r}; known presets: {sorted(PRESETS)}")
    return PRESETS[name]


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
    if preset.fit_support and not {"v_min", "v_max"} <= set(kwargs):
        repeat = suite_action_repeat(env)
        if repeat is None:
            raise ValueError(
                f"preset {name!r} fits the critic support to the suite's rewards ([0, 1] per control step); for env {env!r} "
                "pass v_min and v_max (about min and max reward / (1 - gamma))"
            )
        gamma = float(kwargs.get("gamma", 0.99))  # type: ignore[arg-type]
        kwargs.setdefault("v_min", 0.0)
        kwargs.setdefault("v_max", repeat / (1.0 - gamma))
    return kwargs, env


def suite_action_repeat(env: Any) -> int | None:
    """The action repeat of a suite env (a Gymnasium env or a VecEnv of them), None for other envs."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

    from mompo_envs import DmControlEnv

    if isinstance(env, DummyVecEnv):
        env = env.envs[0]
    elif isinstance(env, VecEnv):  # other VecEnvs: give v_min/v_max
        return None
    unwrapped = getattr(env, "unwrapped", None)
    return int(unwrapped.action_repeat) if isinstance(unwrapped, DmControlEnv) else None


__all__ = [
    "PRESETS",
    "SAC_UPDATE_KWARGS",
    "SIMBA_KWARGS",
    "Preset",
    "build_preset_kwargs",
    "get_preset",
    "preset_env_kwargs",
    "suite_action_repeat",
]
