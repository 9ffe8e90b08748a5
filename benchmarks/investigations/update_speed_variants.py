"""The update benchmark's variants of finished investigations (humanoid runs 1-70: docs/log/), kept so that the
commands in the log still run: ``python benchmarks/update_speed.py --variants small-budget-simba-narrow ...``.

Each is built as ``update_speed.py`` builds every named variant: ``MOMPO.preset("small-budget", ...)`` (a retired
preset: the configuration it named) with the variant's keyword arguments over it.

Most of them are of MOMPO's former SAC task step (``entropy_coef``, ``task_fit=False``, ``soft_target``), which
became :class:`~mompo_sb3.SACWithTeachers` in 0.3 and left MOMPO: those variants build only from a checkout of
commit ea63ee9 (``git worktree add ../mompo-0.2 ea63ee9``), where the log's commands ran.
"""

from __future__ import annotations

from typing import Any

from mompo_sb3.presets import RETIRED_PRESETS, SAC_UPDATE_KWARGS, on_top

#: humanoid run 23's configuration over the small-budget preset (docs/results/humanoid-stand/scripts/run23.sh)
SAC_STYLE = dict(
    tau=0.005, target_update_period=1, action_penalty_epsilon=None, epsilon_mean=1.0, epsilon_stddev=1.0,
    reparam_weight=1.0, entropy_coef="auto", soft_target=True, task_fit=False,
    policy_kwargs={"squash_actions": True, "n_critics": 2, "normalize_observations": False, "critic_encoder": None,
                   "critic_type": "scalar", "net_arch": {"pi": [256, 256], "qf": [256, 256]}},
)  # fmt: skip


#: humanoid run 25's: run 23's with SAC's networks (docs/results/humanoid-stand/scripts/run25.sh)
SAC_NETWORKS = {**SAC_STYLE, "policy_kwargs": {**SAC_STYLE["policy_kwargs"], "torso": "relu", "actor_heads": "sac"}}


def _on_sac_preset(**policy_kwargs: Any) -> dict[str, Any]:
    """The small-budget-sac preset's settings with ``policy_kwargs`` changed."""
    return on_top(SAC_UPDATE_KWARGS, {"policy_kwargs": policy_kwargs})


#: The critics' passes (the online critic's forward and backward, the target's over the B·N pairs) in bfloat16.
_BF16_CRITICS = {"bf16": True}

#: The small-budget-simba-narrow preset's settings (humanoid run 46's), the base of the variants that change it.
_NARROW = RETIRED_PRESETS["small-budget-simba-narrow"][0].kwargs

#: Levers on the small-budget-sac preset: more action samples (8: the humanoid figures'; 20), running observation
#: normalisation, run 28's SimBa critic (a state encoder of 2 residual LayerNorm blocks, width 256, expansion 4,
#: and a 256 head per action), a lighter one (1 block, expansion 2) and that with the action at its input.
SAC_PRESET_LEVERS = {
    "small-budget-sac-n20": {**SAC_UPDATE_KWARGS, "n_action_samples": 20},
    "small-budget-sac-n8": {**SAC_UPDATE_KWARGS, "n_action_samples": 8},
    "small-budget-sac-obsnorm": _on_sac_preset(normalize_observations=True),
    "small-budget-sac-simba": _on_sac_preset(
        normalize_observations=True,
        critic_encoder={"width": 256, "blocks": 2, "expansion": 4},
        net_arch={"pi": [256, 256], "qf": [256]},
    ),
    "small-budget-sac-simba-exp2": _on_sac_preset(
        normalize_observations=True,
        critic_encoder={"width": 256, "blocks": 1, "expansion": 2},
        net_arch={"pi": [256, 256], "qf": [256]},
    ),
    # humanoid run 39's: the same with the action at the encoder's input (SimBa's critic), fp32: the
    # small-budget-simba preset (its kwargs; the variant keeps its older name)
    "small-budget-sac-simba-joint": dict(RETIRED_PRESETS["small-budget-simba"][0].kwargs),
    # humanoid runs 43-44's: that preset with one critic in place of two (SimBa's SAC without clipped double Q)
    "small-budget-simba-one-critic": on_top(
        RETIRED_PRESETS["small-budget-simba"][0].kwargs, {"policy_kwargs": {"n_critics": 1}}
    ),
    # the small-budget-simba-narrow preset (run 46's: small-budget-simba-w128-e4-h128 below, at one update per
    # agent step, which does not change one update's cost)
    "small-budget-simba-narrow": dict(_NARROW),
    # its expansion-2 form (run 59's: small-budget-simba-w128-e2-h128 below at one update per agent step)
    "small-budget-simba-narrow-e2": dict(RETIRED_PRESETS["small-budget-simba-narrow-e2"][0].kwargs),
    # that preset with reward_scale="auto" (runs 64 and 70's): the rewards of each batch scaled from the buffer
    "small-budget-simba-narrow-e2-rscale": dict(RETIRED_PRESETS["small-budget-simba-narrow-e2-rscale"][0].kwargs),
    # narrower SimBa critics (the preset's block at width 128, expansion 2 or 4, and a 128 or 256 head): the
    # preset's design at about the matrix-product work of SAC's 256x256 critics
    **{
        f"small-budget-simba-w128-e{expansion}-h{head}": on_top(
            RETIRED_PRESETS["small-budget-simba"][0].kwargs,
            {
                "policy_kwargs": {
                    "critic_encoder": {"width": 128, "blocks": 1, "expansion": expansion, "action_input": "encoder"},
                    "net_arch": {"pi": [256, 256], "qf": [head]},
                }
            },
        )
        for expansion in (2, 4)
        for head in (128, 256)
    },
    # cheaper forms of the narrow preset, each one change: one critic, a batch of 128 (its learning: humanoid
    # run 51, slower per control step), a 128x128 actor
    "small-budget-simba-narrow-one-critic": on_top(_NARROW, {"policy_kwargs": {"n_critics": 1}}),
    "small-budget-simba-narrow-b128": {**_NARROW, "batch_size": 128},
    "small-budget-simba-narrow-pi128": on_top(_NARROW, {"policy_kwargs": {"net_arch": {"pi": [128, 128], "qf": [128]}}}),
    # the narrow preset with its critics' passes in bfloat16 (where the CPU has it natively: AVX512-BF16 or AMX)
    "small-budget-simba-narrow-bf16": {**_NARROW, **_BF16_CRITICS},
    "small-budget-simba-narrow-b128-bf16": {**_NARROW, **_BF16_CRITICS, "batch_size": 128},
    "small-budget-simba-narrow-e2-bf16": {**RETIRED_PRESETS["small-budget-simba-narrow-e2"][0].kwargs, **_BF16_CRITICS},
}


def run_variants() -> dict[str, dict[str, Any]]:
    """Every investigation variant by name."""
    lean_encoder = {"critic_encoder": {"width": 256, "blocks": 2, "expansion": 2}}
    return {
        "small-budget": {},
        "small-budget-fp32": dict(bf16=False, compile="none"),
        # cheaper variants (not the preset's, not measured for learning): fewer action samples, a narrower block
        "small-budget-n10": dict(n_action_samples=10),
        "small-budget-expansion2": dict(policy_kwargs=lean_encoder),
        "small-budget-lean": dict(n_action_samples=10, policy_kwargs=lean_encoder),
        "small-budget-b128": dict(batch_size=128),
        # run 8's lever: the pathwise task term (one more online-critic pass per update)
        "small-budget-reparam": dict(reparam_weight=1.0),
        # run 11/12's levers: a tanh-squashed policy with the pathwise term, no action penalty
        "small-budget-tanh": dict(reparam_weight=1.0, action_penalty_epsilon=None, policy_kwargs={"squash_actions": True}),
        # run 15's: the tanh policy and the pathwise term with the learned entropy bonus
        "small-budget-tanh-entropy": dict(
            reparam_weight=1.0, action_penalty_epsilon=None, entropy_coef="auto", policy_kwargs={"squash_actions": True}
        ),  # fmt: skip
        "small-budget-lean-b128": dict(n_action_samples=10, batch_size=128, policy_kwargs=lean_encoder),
        # run 23's: SAC's pieces inside MOMPO (scalar critics, two, MLP 256x256; the task's step pathwise alone)
        "sac-style": SAC_STYLE,
        # the same with 4 action samples (with task_fit=False they serve the bootstrap's mean and the teachers only)
        "sac-style-n4": {**SAC_STYLE, "n_action_samples": 4},
        # run 25's: SAC's networks as well (ReLU torsos, clipped log-stddev head)
        "sac-networks": SAC_NETWORKS,
        # run 26's, the small-budget-sac preset: and SAC's bootstrap (2 samples of the current policy at s')
        "small-budget-sac": SAC_UPDATE_KWARGS,
        # the preset's bf16 forced on (its setting before "auto"; emulated, slow, on CPUs without native bf16),
        # forced off (compiled), and fp32 eager
        "small-budget-sac-bf16": {**SAC_UPDATE_KWARGS, "bf16": True},
        "small-budget-sac-fp32-compiled": {**SAC_UPDATE_KWARGS, "bf16": False},
        "small-budget-sac-fp32": {**SAC_UPDATE_KWARGS, "bf16": False, "compile": "none"},
        **SAC_PRESET_LEVERS,
    }
