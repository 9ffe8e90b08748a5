"""The investigation scripts' own machinery (not their timings). Outside CI: ``pytest benchmarks/investigations``."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch as th

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / "benchmarks" / "investigations"), str(ROOT / "benchmarks"), str(ROOT / "tests")]
import ensemble_batching  # noqa: E402
from helpers import small_model  # noqa: E402


def test_ensemble_batching_compares_the_same_function():
    """The batched pass it times is the ensemble's own output and gradient (both torsos, N samples per state)."""
    from mompo_sb3.policies import CriticEnsemble, DistributionalCritic

    th.manual_seed(0)
    for torso in ("relu", "layernorm"):
        ensemble = CriticEnsemble([DistributionalCritic(5, 3, [16, 8], 2, 7, torso=torso) for _ in range(3)])
        with th.no_grad():  # members' LayerNorms told apart (they start alike)
            for parameter in ensemble.parameters():
                parameter.add_(0.1 * th.randn_like(parameter))
        features, actions = th.randn(4, 5), th.randn(6, 4, 3) * 2  # actions beyond [-1, 1]: clipped by both
        reference = ensemble(features.expand(6, 4, 5), actions)
        batched = ensemble_batching.batched_forward(ensemble, features.expand(6, 4, 5), actions)
        assert batched.shape == reference.shape == (6, 4, 3 * 2, 7)
        th.testing.assert_close(batched, reference, rtol=1e-5, atol=1e-6)
        grads = [th.autograd.grad(out.square().sum(), list(ensemble.parameters())) for out in (reference, batched)]
        for ours, theirs in zip(*grads, strict=True):
            th.testing.assert_close(ours, theirs, rtol=1e-4, atol=1e-6)


def test_update_speed_simba_variant_is_the_small_budget_simba_preset():
    """``update_speed.py``'s ``small-budget-sac-simba-joint`` variant (built on ``small-budget`` as the script builds
    every preset variant) is the ``small-budget-simba`` preset up to the categorical support its scalar critics
    do not use: its timings are the preset's."""
    import update_speed_variants

    from mompo_sb3.presets import build_preset_kwargs

    variant = update_speed_variants.SAC_PRESET_LEVERS["small-budget-sac-simba-joint"]
    built, _ = build_preset_kwargs("small-budget", "Pendulum-v1", None, {**variant, "v_min": 0.0, "v_max": 200.0})
    preset, _ = build_preset_kwargs("small-budget-simba", "Pendulum-v1", None, {})
    assert {k: v for k, v in built.items() if k not in {"v_min", "v_max"}} == preset


def test_update_speed_one_critic_variant_is_the_simba_preset_with_one_critic():
    """``small-budget-simba-one-critic`` (humanoid runs 43-44's update) differs from the preset in ``n_critics`` alone."""
    import update_speed_variants

    from mompo_sb3.presets import RETIRED_PRESETS

    variant = update_speed_variants.SAC_PRESET_LEVERS["small-budget-simba-one-critic"]
    preset = RETIRED_PRESETS["small-budget-simba"][0].kwargs
    assert variant["policy_kwargs"] == {**preset["policy_kwargs"], "n_critics": 1}
    assert preset["policy_kwargs"]["n_critics"] == 2
    assert {k: v for k, v in variant.items() if k != "policy_kwargs"} == {
        k: v for k, v in preset.items() if k != "policy_kwargs"
    }


def test_preset_loop_times_the_steps_after_the_warmup_alone():
    """``preset_loop.seconds_per_1000`` trains the preset with the overrides (``learning_starts`` among them) and
    times only the agent steps past the warm-up; a warm-up inside ``learning_starts`` is refused, naming both."""
    import preset_loop

    cheap = {"learning_starts": 40, "batch_size": 16, "compile": "none", "buffer_size": 1000}
    seconds = preset_loop.seconds_per_1000("small-budget-simba-narrow-e2", cheap, warmup=50, steps=20, seed=0)
    assert 0 < seconds < 1e4
    with pytest.raises(ValueError, match=r"--warmup 30 must exceed the preset's learning_starts \(40\)"):
        preset_loop.seconds_per_1000("small-budget-simba-narrow-e2", cheap, warmup=30, steps=20, seed=0)


def test_update_flops_counts_the_products_of_forward_and_backward():
    """``update_flops.matmul_flops``: a Linear layer's forward is 2 B I O, its backward twice that (the input's and the
    weight's gradients); MOMPO's real update is counted (the same count twice, and more with a wider critic)."""
    import update_flops

    layer, inputs = th.nn.Linear(5, 7), th.randn(4, 5, requires_grad=True)
    assert update_flops.matmul_flops(lambda: layer(inputs)) == 2 * 4 * 5 * 7
    assert update_flops.matmul_flops(lambda: layer(inputs).sum().backward()) == 3 * 2 * 4 * 5 * 7
    counts = []
    for qf in ([16], [16], [64]):
        model = small_model(seed=0, policy_kwargs={"net_arch": {"pi": [16], "qf": qf}})
        model.learn(120)
        counts.append(
            update_flops.matmul_flops(lambda model=model: model.train(gradient_steps=1, batch_size=model.batch_size))
        )
    assert counts[0] == counts[1] > 0
    assert counts[2] > counts[0]


def test_update_flops_rate_is_measured():
    import update_flops

    assert update_flops.matmul_rate(64, 64, 64, seconds=0.05) > 1e8  # > 0.1 GFLOP/s on any machine this runs on


@pytest.mark.docs
def test_update_speed_narrow_simba_variant_is_run_46s_command():
    """``small-budget-simba-w128-e4-h128`` is the update humanoid run 46 trained with: the ``small-budget-simba``
    preset with run46.sh's ``--set`` overrides (train_freq aside, which the update's cost does not see)."""
    import update_speed_variants
    from test_sac_networks import run_script_overrides

    from mompo_sb3.presets import build_preset_kwargs

    overrides = run_script_overrides("run46.sh")
    assert overrides.pop("train_freq") == 1
    recorded, _ = build_preset_kwargs("small-budget-simba", "Pendulum-v1", None, overrides)
    variant, _ = build_preset_kwargs("small-budget-simba", "Pendulum-v1", None,
                                     update_speed_variants.SAC_PRESET_LEVERS["small-budget-simba-w128-e4-h128"])  # fmt: skip
    assert recorded == variant
    assert recorded["policy_kwargs"]["critic_encoder"] == {"width": 128, "blocks": 1, "expansion": 4,
                                                           "action_input": "encoder"}  # fmt: skip


@pytest.mark.parametrize(
    ("name", "older_name"),
    [("small-budget-simba-narrow", "small-budget-simba-w128-e4-h128"),
     ("small-budget-simba-narrow-e2", "small-budget-simba-w128-e2-h128")],
)  # fmt: skip
def test_update_speed_narrow_preset_variant_is_the_preset(name, older_name):
    """``small-budget-simba-narrow`` (and its ``-e2`` form) in ``update_speed.py`` is the preset of that name, and the
    same update as ``small-budget-simba-w128-e4-h128`` (``-e2-h128``): they differ in ``train_freq`` alone, which one
    update's cost does not see."""
    import update_speed_variants

    from mompo_sb3.presets import RETIRED_PRESETS

    variant = update_speed_variants.SAC_PRESET_LEVERS[name]
    assert variant == dict(RETIRED_PRESETS[name][0].kwargs)
    older = update_speed_variants.SAC_PRESET_LEVERS[older_name]
    assert {k: v for k, v in variant.items() if k != "train_freq"} == {k: v for k, v in older.items() if k != "train_freq"}
    assert (variant["train_freq"], older["train_freq"]) == (1, 2)


def test_update_speed_torch_relu_baseline_swaps_every_relu_and_keeps_the_outputs():
    """``-torch-relu`` variants: every ``mompo_sb3.policies.ReLU`` of the policy (actor, critics, targets, SimBa
    blocks) becomes torch's ``nn.ReLU``, and the networks compute the same values."""
    import update_speed

    from mompo_sb3 import MOMPO
    from mompo_sb3.policies import ReLU

    model = MOMPO.preset("small-budget-simba-narrow", "MlpPolicy", "Pendulum-v1",
                         policy_kwargs={"net_arch": {"pi": [16, 16], "qf": [16]}, "v_min": 0.0, "v_max": 200.0}, seed=0)  # fmt: skip
    obs = th.randn(5, 3)
    actions = th.rand(5, 1) * 2 - 1
    with th.no_grad():
        before = (model.policy.actor(obs)[0], model.policy.critic(obs, actions))
    n_ours = sum(isinstance(m, ReLU) for m in model.policy.modules())
    assert n_ours >= 4  # the actor's two hidden layers, a block per critic and target at least
    assert update_speed.use_torch_relu(model.policy) == n_ours  # mompo_sb3.policies.use_torch_relu
    assert not any(isinstance(m, ReLU) for m in model.policy.modules())
    assert sum(type(m) is th.nn.ReLU for m in model.policy.modules()) == n_ours
    with th.no_grad():
        after = (model.policy.actor(obs)[0], model.policy.critic(obs, actions))
    th.testing.assert_close(after, before, rtol=0, atol=0)


def test_bf16_error_compares_the_critics_own_evaluations():
    """``bf16_error.bf16_error`` on a trained model and its buffer: the bf16 target's Q differs from fp32's by a little
    (not 0: it is rounded; well under the Q scale), the pathwise gradient mostly agrees, and a buffer smaller than the
    batch is refused with its size."""
    import bf16_error

    model = small_model(seed=0, learning_starts=50)
    model.learn(200)
    out = bf16_error.bf16_error(model, batch_size=64, samples=4, seed=0)
    assert 0 < out["error_mean"] <= out["error_max"] < 0.05 * abs(out["q_mean"]) + 0.05, out
    assert out["action_spread"] > 0 and out["gradient_cosine_median"] > 0.9, out
    with pytest.raises(ValueError, match=r"holds 200 transitions; batch_size=256"):
        bf16_error.bf16_error(model, batch_size=256)
