"""The speed options: bf16 online critic, compiled update, allocator tuning, and their equivalences."""

from __future__ import annotations

import platform
import sys
import warnings

import numpy as np
import pytest
import torch as th
from helpers import SMALL

from mompo_sb3 import MOMPO
from mompo_sb3.losses import categorical_l2_project
from mompo_sb3.runtime import tune_allocator


def test_tune_allocator_is_applied_once_on_glibc():
    first = tune_allocator()
    assert isinstance(first, bool)
    if sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc":
        assert first is True


def test_projection_propagates_a_nan_return_without_failing():
    atoms = th.linspace(-10, 10, 11)
    probs = th.softmax(th.randn(3, 11), -1)
    rewards = th.tensor([1.0, float("nan"), -2.0])
    out = categorical_l2_project(probs, rewards, th.full((3,), 0.9), atoms)
    assert th.isnan(out[1]).any()  # reaches the loss and the non-finite check
    assert th.isfinite(out[[0, 2]]).all() and th.allclose(out[[0, 2]].sum(-1), th.ones(2))


def one_batch_gradients(model, data):
    """Critic loss and critic gradient of one update's losses on a fixed batch (no optimizer step)."""
    from mompo_sb3.update import update_losses

    target = model._target_pass(data)
    losses, _ = update_losses(model.policy, data.observations, data.actions, data.next_observations, target,
                              model._update_config())  # fmt: skip
    model.critic.optimizer.zero_grad()
    losses.critic_loss.backward()
    grad = th.cat([p.grad.flatten() for p in model.critic.parameters()])
    return losses.critic_loss.item(), grad


def test_bf16_critic_gives_the_fp32_loss_and_gradient_direction():
    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(300)  # a critic with some structure
    data = model.replay_buffer.sample(256)
    th.manual_seed(1)
    loss32, grad32 = one_batch_gradients(model, data)
    model.bf16_critic = True
    th.manual_seed(1)
    loss16, grad16 = one_batch_gradients(model, data)
    assert loss16 == pytest.approx(loss32, rel=2e-2)
    cosine = th.nn.functional.cosine_similarity(grad16, grad32, dim=0).item()
    assert cosine > 0.98, cosine


def gradients(losses, model):
    model.policy.zero_grad(set_to_none=True)
    losses.sum().backward()
    return [p.grad.clone() for p in model.policy.parameters() if p.grad is not None]


@pytest.mark.parametrize("bf16", [False, True], ids=["fp32", "bf16"])
def test_compiled_update_equals_the_eager_update_and_does_not_recompile(tmp_path, bf16):
    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, compile="update", bf16=bf16, **SMALL)
    rtol = 2e-2 if bf16 else 1e-4  # bf16: rounding happens at other points in the fused kernels
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # a fallback to eager would warn
        model.learn(80)  # 30 updates, 3 target updates
    functions = model._update_functions()
    assert functions.losses.active and functions.distributions.active  # still compiled, no fallback
    # On one batch, the compiled graphs give the eager values and gradients (fused kernels only reorder sums).
    data = model.replay_buffer.sample(32)
    gamma_n = model.gamma * (1.0 - data.dones.squeeze(-1))
    inputs = (data.next_observations, data.rewards, gamma_n, th.randn(8, 32, 1))
    for fast, slow in zip(functions.distributions.compiled(*inputs), functions.eager_distributions(*inputs), strict=True):
        if slow is None:  # the trust regions' reference: only with trust_region_policy="target" and online samples
            assert fast is None
            continue
        assert th.allclose(fast, slow, rtol=rtol, atol=rtol * 1e-2)
    target = model._target_pass(data)
    args = (data.observations, data.actions, data.next_observations, target)
    fast_losses, fast_stats = functions.losses.compiled(*args)
    slow_losses, slow_stats = functions.eager_losses(*args)
    assert fast_losses._fields == slow_losses._fields and list(fast_stats) == list(slow_stats)
    assert th.allclose(fast_losses.stacked(), slow_losses.stacked(), rtol=rtol, atol=1e-6)
    for name in slow_stats:
        assert th.allclose(fast_stats[name], slow_stats[name], rtol=rtol, atol=1e-6), name
    fast_losses, slow_losses = fast_losses.stacked(), slow_losses.stacked()
    for fast, slow in zip(gradients(fast_losses, model), gradients(slow_losses, model), strict=True):
        if bf16:
            assert th.nn.functional.cosine_similarity(fast.flatten(), slow.flatten(), dim=0) > 0.99
        else:
            assert th.allclose(fast, slow, rtol=1e-3, atol=1e-5 * slow.abs().max().item() + 1e-8)
    # Target updates change the bf16/fp32 target weights in place: training on never recompiles.
    with th._dynamo.config.patch(error_on_recompile=True), warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        model.learn(30, reset_num_timesteps=False)
    assert model._update_functions() is functions and functions.losses.active and functions.distributions.active
    model.save(tmp_path / "compiled")
    loaded = MOMPO.load(tmp_path / "compiled", env=model.get_env())
    assert loaded.compile == "update" and loaded._update is None  # rebuilt at its first update
    obs = model.get_env().reset()
    np.testing.assert_allclose(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0], rtol=1e-6
    )


def test_set_training_mode_follows_predict_and_train():
    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(60)
    model.predict(model.get_env().reset())
    assert not model.policy.training and not any(m.training for m in model.policy.actor.modules())
    model.train(gradient_steps=1, batch_size=16)
    assert model.policy.training and all(m.training for m in model.policy.critic.modules())


@pytest.mark.parametrize("dict_obs", [True, False], ids=["dict-obs", "box-obs+teacher"])
def test_compiled_update_with_dict_observations_or_a_teacher(tmp_path, dict_obs):
    import gymnasium as gym

    import mompo_envs  # noqa: F401
    from mompo_sb3.teachers import Teacher

    env = gym.make("mompo/point_mass-origin-v0", flat_observation=not dict_obs)
    policy = "MultiInputPolicy" if dict_obs else "MlpPolicy"
    teachers = []
    if not dict_obs:  # teachers read Box observations
        MOMPO(policy, env, seed=1, **SMALL).save(tmp_path / "teacher")
        teachers = [Teacher.load(tmp_path / "teacher.zip")]
    model = MOMPO(policy, env, n_steps=1, seed=0, compile="update", bf16="target", teachers=teachers, **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # a fallback to eager would warn
        model.learn(120)
    assert model._update.losses.active and model._update.distributions.active
    assert np.isfinite(model.logger.name_to_value["train/critic_loss"])
    if teachers:
        assert np.isfinite(model.logger.name_to_value["train/teacher_0/kl_q_rel"])


def test_compiled_update_with_learned_bounds_warns_and_runs_eager(tmp_path):
    from mompo_sb3.teachers import Teacher

    MOMPO("MlpPolicy", "Pendulum-v1", seed=1, **SMALL).save(tmp_path / "teacher")
    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, compile="update", teacher_epsilon="learned",
                  teachers=[Teacher.load(tmp_path / "teacher.zip")], **SMALL)  # fmt: skip
    with pytest.warns(UserWarning, match="learned-epsilon E-step .* runs eager"):
        model.learn(70)
    assert not hasattr(model._update.losses, "active")  # eager
    assert model._update.distributions.active  # the target pass still compiles
    assert np.isfinite(model.logger.name_to_value["train/teacher_0/epsilon"])


@pytest.mark.parametrize("native", [True, False])
def test_auto_bf16_follows_the_device_and_is_decided_again_at_load(native, monkeypatch, tmp_path):
    from mompo_sb3 import runtime

    monkeypatch.setattr(runtime, "native_bf16", lambda device="cpu": native)
    model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, bf16="auto", **SMALL)
    assert (model.bf16_target, model.bf16_critic) == (native, native)
    assert (model.bf16_target_request, model.bf16_critic_request) == ("auto", "auto")
    model.save(tmp_path / "m.zip")
    monkeypatch.setattr(runtime, "native_bf16", lambda device="cpu": not native)  # another machine
    loaded = MOMPO.load(tmp_path / "m.zip")
    assert (loaded.bf16_target, loaded.bf16_critic) == (not native, not native)
    assert loaded.bf16_target_request == "auto"
    off = MOMPO.load(tmp_path / "m.zip", bf16_target=False)  # a new request at load wins over the saved one
    assert off.bf16_target is False and off.bf16_target_request is False and off.bf16_critic == (not native)
    fp32 = MOMPO.load(tmp_path / "m.zip", bf16=False)  # the constructor's form, both parts
    assert (fp32.bf16_target, fp32.bf16_critic, fp32.bf16_critic_request) == (False, False, False)


def test_forced_bf16_on_a_device_without_it_warns_and_stays_on(monkeypatch):
    from mompo_sb3 import runtime

    monkeypatch.setattr(runtime, "native_bf16", lambda device="cpu": False)
    with pytest.warns(UserWarning, match=r"bf16_critic=True on a device without native bf16.*'auto' picks fp32"):
        model = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, bf16="critic", **SMALL)
    assert model.bf16_critic is True and model.bf16_target is False


@pytest.mark.parametrize("value", ["yes", 1, None, 0.5])
def test_a_bad_bf16_option_names_the_value(value):
    with pytest.raises(ValueError, match=rf"bf16={value!r} is not allowed; use False, True .*'auto'"):
        MOMPO("MlpPolicy", "Pendulum-v1", bf16=value, **SMALL)


def test_bf16_by_part():
    model = MOMPO("MlpPolicy", "Pendulum-v1", bf16={"target": "auto"}, **SMALL)
    assert (model.bf16_target_request, model.bf16_critic_request) == ("auto", False)
    with pytest.raises(ValueError, match=r"unknown part\(s\) \['policy'\]; the parts are \('target', 'critic'\)"):
        MOMPO("MlpPolicy", "Pendulum-v1", bf16={"policy": True}, **SMALL)
    with pytest.raises(ValueError, match=r"bf16_critic='on' is not allowed; use True, False or 'auto'"):
        MOMPO("MlpPolicy", "Pendulum-v1", bf16={"critic": "on"}, **SMALL)


def test_native_bf16_reports_the_cpu_flags():
    from mompo_sb3.runtime import native_bf16

    flags = th.cpu._is_avx512_bf16_supported() or th.cpu._is_amx_tile_supported()
    assert native_bf16("cpu") is bool(flags)
    assert native_bf16(th.device("meta")) is False


def test_cpu_settings_are_process_wide_checked_and_followed(monkeypatch):
    from helpers import small_model

    from mompo_sb3 import runtime

    with pytest.raises(ValueError, match=r"flush_denormal='yes' is not allowed; use True or False"):
        runtime.configure(flush_denormal="yes")
    allocator_calls, flush_calls = [], []
    monkeypatch.setattr(runtime, "tune_allocator", lambda: allocator_calls.append(True) or True)
    monkeypatch.setattr(th, "set_flush_denormal", lambda on: flush_calls.append(on) or True)
    monkeypatch.setattr(runtime, "CPU_SETTINGS", runtime.CpuSettings())
    assert runtime.configure(flush_denormal=False, tune_allocator=False) is runtime.CPU_SETTINGS
    model = small_model(learning_starts=20)
    model.learn(30)
    assert allocator_calls == [] and flush_calls == []  # off: neither applied
    runtime.configure(flush_denormal=True, tune_allocator=True)
    model = small_model(learning_starts=20)
    model.learn(30)
    assert allocator_calls == [True] and flush_calls[:2] == [True, False]  # on during updates, set back after
