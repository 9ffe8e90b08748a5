"""SAC's networks and bootstrap inside MOMPO: ``policy_kwargs.torso="relu"`` (ReLU MLP torsos),
``policy_kwargs.actor_heads="sac"`` (a clipped log-stddev head) and ``MOMPO(bootstrap_policy="online")``; the
presets of SACWithTeachers."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import pytest
import torch as th
from helpers import small_model, squashed_log_prob
from torch import nn

from mompo_sb3 import MOMPO, SACWithTeachers, Teacher
from mompo_sb3.policies import AutocastCritic, LowPrecisionCritic, ReLU
from mompo_sb3.presets import make
from mompo_sb3.teachers import TeacherLoadError
from mompo_teachers.train import evaluate

NETS = dict(net_arch=dict(pi=[32, 32], qf=[32, 32]), squash_actions=True)


def sac_networks(torso="relu", actor_heads="sac", **kwargs):
    options = dict(
        seed=0, action_penalty_epsilon=None, reparam_weight=1.0,
        policy_kwargs={**NETS, "critic_type": "scalar", "n_critics": 2, "torso": torso, "actor_heads": actor_heads},
    )  # fmt: skip
    return small_model(**{**options, **kwargs})


def layer_types(module: nn.Module) -> list[type]:
    return [type(m) for m in module]


def test_the_default_torso_is_the_papers():
    model = small_model(seed=0)
    assert layer_types(model.policy.actor.encoder) == [nn.Linear, nn.LayerNorm, nn.Tanh, nn.Linear, nn.ELU]
    assert layer_types(model.policy.critic.torso) == [nn.Linear, nn.LayerNorm, nn.Tanh, nn.Linear, nn.ELU]


def test_relu_torso_is_sacs_mlp_in_the_actor_and_every_critic():
    model = sac_networks()
    relu_mlp = [nn.Linear, ReLU, nn.Linear, ReLU]  # mompo_sb3.policies.ReLU: an nn.ReLU (tests/test_relu.py)
    assert layer_types(model.policy.actor.encoder) == relu_mlp
    for critic in (*model.policy.critic.members, *model.policy.critic_target.members):
        assert layer_types(critic.torso) == relu_mlp


def test_sac_heads_give_the_clipped_log_stddev():
    actor = sac_networks().policy.actor
    features = th.randn(4, 3)
    hidden = actor.encoder(features)
    mean, stddev = actor(features)
    th.testing.assert_close(mean, actor.mean_head(hidden))
    th.testing.assert_close(stddev, actor.stddev_head(hidden).clamp(-20.0, 2.0).exp())
    with th.no_grad():
        actor.stddev_head.bias.fill_(50.0)
        assert th.allclose(actor(features)[1], th.full_like(stddev, 2.0).exp())
        actor.stddev_head.bias.fill_(-50.0)
        assert th.allclose(actor(features)[1], th.full_like(stddev, -20.0).exp())
    # PyTorch's default init (not the paper's ~1e-4 one): the means differ from state to state from the start
    assert sac_networks().policy.actor.mean_head.weight.abs().max() > 1e-2


def test_mpo_heads_start_at_init_std_everywhere():
    actor = small_model(seed=0, policy_kwargs=dict(net_arch=[16], init_std=0.3)).policy.actor
    th.testing.assert_close(actor(th.randn(4, 3))[1], th.full((4, 1), 0.3), atol=1e-3, rtol=0)


@pytest.mark.parametrize(("name", "value"), [("torso", "tanh"), ("torso", None), ("actor_heads", "sb3"), ("actor_heads", 1)])
def test_bad_network_option_is_named(name, value):
    allowed = {"torso": r"\('layernorm', 'relu'\)", "actor_heads": r"\('mpo', 'sac'\)"}[name]
    with pytest.raises(ValueError, match=rf"{name} must be one of {allowed}, got {value!r}"):
        small_model(seed=0, policy_kwargs={"net_arch": [16], name: value})


@pytest.mark.parametrize("value", ["current", "", None])
def test_bad_bootstrap_policy_is_named(value):
    with pytest.raises(ValueError, match=rf"bootstrap_policy must be one of \('target', 'online'\), got {value!r}"):
        small_model(seed=0, bootstrap_policy=value)


@pytest.mark.parametrize("online", [False, True])
def test_the_bootstrap_samples_the_chosen_policy(online):
    model = sac_networks(bootstrap_policy="online" if online else "target", tau=0.005, target_update_period=1)
    model.learn(200)  # 150 updates: the Polyak target policy now lags the current one
    data = model.replay_buffer.sample(16)
    target = model._target_pass(data)
    policy = model.policy
    with th.no_grad():
        current, lagging = policy.distribution(data.next_observations), policy.distribution(data.next_observations, True)
    assert not th.allclose(current[0], lagging[0])
    expected = current if online else lagging
    th.testing.assert_close(target.mean_old, expected[0])
    th.testing.assert_close(target.stddev_old, expected[1])
    assert model._update_config().online_bootstrap is online


def test_options_survive_save_load(tmp_path):
    model = sac_networks(bootstrap_policy="online")
    model.learn(120)
    model.save(tmp_path / "m.zip")
    loaded = MOMPO.load(tmp_path / "m.zip", env=model.get_env())
    assert (loaded.policy.torso, loaded.policy.actor_heads, loaded.bootstrap_policy) == ("relu", "sac", "online")
    obs = th.as_tensor(model.replay_buffer.sample(8).observations)
    with th.no_grad():
        for a, b in zip(loaded.policy.distribution(obs), model.policy.distribution(obs), strict=True):
            th.testing.assert_close(a, b)
    loaded.learn(20)  # trains on after loading


@pytest.mark.parametrize(("torso", "actor_heads"), [("relu", "sac"), ("relu", "mpo"), ("layernorm", "sac")])
def test_teacher_density_equals_the_models(torso, actor_heads, tmp_path):
    model = sac_networks(torso, actor_heads)
    model.learn(120)
    model.save(tmp_path / "m.zip")
    teacher = Teacher.load(tmp_path / "m.zip")
    assert teacher.log_std_head is (actor_heads == "sac")
    gen = th.Generator().manual_seed(0)
    obs = th.randn(32, 3, generator=gen)
    actions = th.rand(32, 1, generator=gen) * 1.8 - 0.9
    with th.no_grad():
        mean, std = model.policy.distribution(obs)
    th.testing.assert_close(teacher.log_prob(obs, actions), squashed_log_prob(mean, std, actions), rtol=1e-4, atol=1e-4)


def with_edited_data(path: Path, out: Path, edit) -> Path:
    """A copy of a model zip whose JSON ``data`` entry went through ``edit(data)`` (in place)."""
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.namelist():
            content = src.read(item)
            if item == "data":
                data = json.loads(content)
                edit(data)
                content = json.dumps(data).encode()
            dst.writestr(item, content)
    return out


@pytest.mark.parametrize(("key", "value", "message"), [
    ("torso", "gelu", r"torso 'gelu' is not one of \('layernorm', 'relu'\)"),
    ("actor_heads", "beta", r"actor_heads 'beta' is not one of \('mpo', 'sac'\)"),
])  # fmt: skip
def test_teacher_refuses_an_unknown_network_form(key, value, message, tmp_path):
    model = sac_networks()
    model.save(tmp_path / "m.zip")

    def edit(data):
        assert data["policy_kwargs"][key] in ("relu", "sac")
        data["policy_kwargs"][key] = value

    with pytest.raises(TeacherLoadError, match=message):
        Teacher.load(with_edited_data(tmp_path / "m.zip", tmp_path / "bad.zip", edit))


def test_a_relu_teacher_with_the_wrong_layer_shape_is_refused(tmp_path):
    model = sac_networks()
    model.save(tmp_path / "m.zip")

    def edit(data):
        data["policy_kwargs"]["net_arch"] = {"pi": [32, 16], "qf": [32, 32]}  # the weights are 32 x 32

    with pytest.raises(TeacherLoadError, match=r"actor\.encoder\.2\.weight has shape \(32, 32\).* need \(16, 32\)"):
        Teacher.load(with_edited_data(tmp_path / "m.zip", tmp_path / "bad.zip", edit))


def test_bf16_target_of_a_relu_critic_runs_under_autocast_and_matches_fp32():
    model = sac_networks(bf16="target", policy_kwargs={**NETS, "torso": "relu"})  # one categorical MLP critic
    assert isinstance(model._low_precision_critic(), AutocastCritic)
    assert isinstance(small_model(seed=0, bf16="target")._low_precision_critic(), LowPrecisionCritic)
    model.learn(120)
    features, actions = th.randn(16, 3), th.rand(4, 16, 1) * 2 - 1
    with th.no_grad():
        reference = model.critic_target.forward_samples(features, actions)
    fast = model._low_precision_critic()(features, actions)
    th.testing.assert_close(fast, reference, atol=3e-2, rtol=3e-2)


def test_humanoid_sac_preset_builds_sac_with_teachers_on_its_networks():
    """``humanoid-sac`` is SACWithTeachers: two scalar critics on a SimBa-style encoder of width 128 (expansion 2,
    the action at its input), observation normalisation, reward scaling, one update per agent step, action
    repeat 2, fp32, the gradient clipped at 40; a keyword beside the preset wins over it."""
    model = SACWithTeachers.preset("humanoid-sac", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000, seed=0)
    assert type(model) is SACWithTeachers and model.get_env().envs[0].unwrapped.action_repeat == 2
    policy = model.policy
    assert (policy.torso, policy.actor_heads, policy.critic_type, policy.n_critics) == ("relu", "sac", "scalar", 2)
    members = list(policy.critic.members)
    assert all(m.action_input == "encoder" and m.embed.out_features == 128 for m in members)
    assert policy.obs_normalizer is not None and policy.squash_actions and policy.log_entropy_coef.requires_grad
    assert (model.reward_scale, model.train_freq.frequency, model.n_action_samples, model.max_grad_norm) == (
        "auto",
        1,
        2,
        40.0,
    )
    assert model.bf16_critic is False and model.target_update_interval == 1 and model.tau == 0.005
    other = SACWithTeachers.preset("humanoid-sac", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000,
                                   policy_kwargs={"normalize_observations": False})  # fmt: skip
    assert other.policy.obs_normalizer is None and other.policy.critic.members[0].action_input == "encoder"


def test_a_preset_of_the_other_class_is_refused_and_make_builds_either():
    with pytest.raises(ValueError, match=r"preset 'humanoid-sac' is SACWithTeachers's, not MOMPO's"):
        MOMPO.preset("humanoid-sac", "MlpPolicy", "Pendulum-v1")
    with pytest.raises(ValueError, match=r"preset 'humanoid-teachers' is MOMPO's, not SACWithTeachers's"):
        SACWithTeachers.preset("humanoid-teachers", "MlpPolicy", "mompo/point_mass-origin-v0")
    assert type(make("humanoid-sac", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000)) is SACWithTeachers
    assert type(make("humanoid-teachers", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000)) is MOMPO


def test_the_retired_sac_step_presets_build_sac_with_teachers_with_what_they_named():
    with pytest.warns(FutureWarning, match="'small-budget-sac' is retired .*builds SACWithTeachers.*'humanoid-sac'"):
        model = make("small-budget-sac", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000, seed=0)
    assert type(model) is SACWithTeachers and model.get_env().envs[0].unwrapped.action_repeat == 2
    policy = model.policy
    assert policy.obs_normalizer is None and policy.critic_type == "scalar" and policy.n_critics == 2
    assert (model.n_action_samples, model.train_freq.frequency, model.bf16_critic_request) == (2, 2, "auto")
    narrow = make("small-budget-simba-narrow", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000)
    assert [m.embed.out_features for m in narrow.policy.critic.members] == [128, 128]
    assert narrow.train_freq.frequency == 1 and narrow.policy.obs_normalizer is not None


@pytest.mark.slow
@pytest.mark.usefixtures("one_torch_thread")  # the threshold was checked at 1 thread
def test_humanoid_sac_preset_learns_pendulum():
    """CI-sized learning check of the ``humanoid-sac`` preset on Pendulum-v1: its critics as they are (SimBa-style,
    width 128), reward scaling and one update per agent step, with a smaller actor and updates from 1k steps:
    >= -300 after 6k steps on 10 seeded episodes."""
    model = SACWithTeachers.preset(
        "humanoid-sac", "MlpPolicy", "Pendulum-v1", seed=0, learning_starts=1000,
        policy_kwargs=dict(net_arch=dict(pi=[64, 64], qf=[128])),
    )  # fmt: skip
    model.learn(6000)
    mean_return = evaluate(model, "Pendulum-v1", episodes=10, seed=0)["return_mean"]
    assert mean_return >= -300, mean_return
