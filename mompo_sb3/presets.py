"""Named configurations of MOMPO: the paper's, and one for learning the humanoid on a small budget.

``MOMPO.preset("small-budget", "MlpPolicy", "mompo/humanoid-stand-v0")`` builds the agent and
its environment in one word; any keyword argument passed beside it wins over the preset's.
Each lever of ``small-budget`` stands alone (a keyword argument of ``MOMPO``, its policy or the
suite's environments) and its effect is measured in ``docs/benchmarks.md``:

| lever | setting | why (``docs/humanoid.md``) |
|---|---|---|
| observation normalisation | ``policy_kwargs.normalize_observations=True`` | running mean/var inside the model |
| critic support fitted to the rewards | ``v_min=0``, ``v_max=action_repeat / (1 - gamma)``, 101 atoms, ``atom_spacing="symlog"`` (gaps of 0.001 near 0, ~10% apart above 1) | resolves small early returns |
| critic that encodes the state once | ``policy_kwargs.critic_encoder`` (2 residual LayerNorm blocks, width 256), head ``qf=[256]`` | the B x N target pairs cost a small head each |
| replay ratio | ``train_freq=2``: one update per 2 agent steps (0.25 per control step with action repeat 2), what 2 cores afford for 1M control steps in 2 hours | |
| action repeat | env ``action_repeat=2`` | half the decisions per episode |
| speed | ``bf16_target="auto"``, ``bf16_critic="auto"`` (bf16 where the CPU has it natively, fp32 elsewhere), ``compile_update`` | the update's cost |

``small-budget-sac`` keeps that budget (replay ratio, action repeat, speed options) and takes the
task's policy step and critic from SAC (humanoid run 26, the configuration that learns
humanoid-stand here): two scalar critics learned by squared error (``critic_type="scalar"``,
``n_critics=2``), ReLU MLPs of 256x256 (``torso="relu"``) and SAC's actor heads
(``actor_heads="sac"``), raw observations, the task's step the pathwise one alone in reward units
(``task_fit=False``, ``reparam_weight=1``) with SAC's learned entropy bonus in the step and in the
critic's target (``entropy_coef="auto"``, ``soft_target=True``), the bootstrap from 2 samples of the
current policy (``bootstrap_policy="online"``, ``n_action_samples=2``), one-step returns, Polyak
targets (``tau=0.005`` every update), lr 3e-4, no action penalty, loose trust regions (1.0). Teacher
objectives keep MO-MPO's E-step and weighted fit, each with its own bound, but over the preset's 2
samples of the current policy: their fit then has no trust region across updates, and learned bounds
need ``teacher_epsilon_max < log 2``. With teachers, pass ``n_action_samples`` (e.g. 20) beside the
preset; how well the preset composes teachers is not measured yet.

``small-budget-simba`` is ``small-budget-sac`` with the two levers that took the humanoid off the
floor sooner and higher (humanoid runs 39, 41 and 42, the shipped stand teacher's command): running
observation normalisation inside the model, and SimBa's critic for each of the two scalar critics
(the observation and the action through one residual LayerNorm block of width 256, expansion 2,
``critic_encoder={"width": 256, "blocks": 1, "expansion": 2, "action_input": "encoder"}``, then a
256 head), with a 256x256 actor, in fp32 (``bf16_target=False, bf16_critic=False``: the runs were
measured so; the update costs 2.3-2.6x ``small-budget-sac``'s, ``docs/benchmarks.md``; with bf16 critics the
narrow and e2 presets below stayed at the reward floor to 400k control steps on seed 0 where fp32 left it at 200k,
humanoid runs 67-69). On humanoid-stand
it reached 520.4 (seed 0) and 780.3 (seed 1) at 1M control steps (``docs/humanoid.md``).

``small-budget-simba-narrow`` is ``small-budget-simba`` with a narrower critic and twice the replay ratio (humanoid
run 46's command): the residual block at width 128 (expansion 4: 128 -> 512 -> 128, the action at its input) and a
128 head, about the matrix-product work of SAC's 256x256 critics (1.31 GFLOP per update against the preset's 2.67;
the update 1.29x SAC's since the sign-backward ReLU of the nineteenth session, 1.35-1.48x before, against 2.16-2.30x, ``docs/benchmarks.md``), with one update per agent step (``train_freq=1``: 0.5 per control step with
action repeat 2). On humanoid-stand, seed 0, it reached 672.1 at 550k control steps (the first seed-0 run over 600),
819.1 at 750k and 865.5 at 1M, 3.95 h on 2 cores (``docs/humanoid.md``, run 46; its best model, 869.1 at 950k, is the
shipped stand teacher). On seeds 1 and 2 it learns more slowly (482.0 and 572.4 at 650k, runs 47-48; seed 2 alone on
2 cores, run 50: 533.4 at 700k in 2.01 h; seed 1 alone on 2 cores, run 52: 512.5 at 1M in 3.75 h). With a batch of 128 (half the update's
products) it learned more slowly on seed 0: 480.8 at 600k against 771.7 (run 51).

``small-budget-simba-narrow-e2`` is ``small-budget-simba-narrow`` with the residual block at expansion 2 (128 -> 256 ->
128; humanoid run 59's command): SAC's critics' matrix-product work (0.84 GFLOP per update) and 0.79x the narrow
preset's update (16.9 against 21.4 ms, 1.15x SB3's SAC, ``docs/benchmarks.md``). On humanoid-stand, seed 0, it learned
more slowly per control step (375.9 at 600k against 771.7) and faster per hour: 703.9 at 700k control steps in
1.55 h, 757.7 at 1M in 2.21 h on 2 cores. Its other seeds vary widely (seed 1 over 600 within 2 hours, seed 2 still
at the floor at 800k): every seed of both narrow presets is in ``docs/humanoid.md``, "Every seed at a glance", a
table generated from the committed eval CSVs.

``small-budget-simba-narrow-e2-rscale`` is ``small-budget-simba-narrow-e2`` with ``reward_scale="auto"`` (humanoid runs
64 and 70's command): the critics learn the return in units of the stored rewards' mean absolute value (read from
the replay buffer every 1000 updates, at most 100x), so that their values stay ~1 / (1 - gamma) whether the humanoid
earns ~0.01 per step on the floor or ~1 standing (MR.Q's reward scaling). The update is the e2 preset's (the scale
is one multiplication per batch: 9.1-9.5 ms both, ``docs/benchmarks.md``); the training loop measured ~1.06x at the
median (``benchmarks/preset_loop.py``). On humanoid-stand, seed 0: 614.7 at 700k control steps (run 64, an AVX2 VM,
2.21 h) and **645.3 at 900k in 1.93 h** (run 70) on the AVX-512 Zen 5 VM where the e2 preset alone ended at 548.0
(run 66); on seed 2, 441.5 at 750k (run 63, where the e2 preset alone stayed at the floor to 800k). Two seeds, three
runs: evidence for the lever, not a verdict on it (``docs/humanoid.md``).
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
#: humanoid run 26's settings over ``small-budget`` (docs/results/humanoid-stand/scripts/run26.sh)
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
#: humanoid runs 39, 41 and 42's ``--set`` overrides on ``small-budget-sac`` (docs/results/humanoid-stand/scripts/)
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
#: humanoid run 46's ``--set`` overrides on ``small-budget-simba`` (docs/results/humanoid-stand/scripts/run46.sh)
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
    "256x256 critics' work) and one update per agent step (0.5 per control step): humanoid run 46's configuration.",
    NARROW_SIMBA_KWARGS,
)
#: humanoid run 59's ``--set`` override on ``small-budget-simba-narrow`` (docs/results/humanoid-stand/scripts/run59.sh)
NARROW_E2_KWARGS: dict[str, Any] = {
    "policy_kwargs": {"critic_encoder": {**NARROW_SIMBA_KWARGS["policy_kwargs"]["critic_encoder"], "expansion": 2}},
}
_add_preset_on(
    "small-budget-simba-narrow",
    "small-budget-simba-narrow-e2",
    "small-budget-simba-narrow with the residual block's expansion 2 (128 -> 256 -> 128): SAC's 256x256 critics' "
    "matrix-product work and about SAC's update time; humanoid run 59's configuration.",
    NARROW_E2_KWARGS,
)
#: humanoid runs 64 and 70's ``--set`` override on ``small-budget-simba-narrow-e2`` (scripts/run64.sh, run70.sh)
REWARD_SCALE_KWARGS: dict[str, Any] = {"reward_scale": "auto"}
_add_preset_on(
    "small-budget-simba-narrow-e2",
    "small-budget-simba-narrow-e2-rscale",
    "small-budget-simba-narrow-e2 with reward_scale='auto' (the critics learn the return divided by the stored rewards' "
    "mean absolute value, at most 100x): humanoid runs 64 and 70's configuration.",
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
