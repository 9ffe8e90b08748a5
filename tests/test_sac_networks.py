"""SAC's networks and bootstrap inside MOMPO: ``policy_kwargs.torso="relu"`` (ReLU MLP torsos),
``policy_kwargs.actor_heads="sac"`` (a clipped log-stddev head) and ``MOMPO(bootstrap_policy="online")``."""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import pytest
import torch as th
from helpers import small_model, squashed_log_prob
from torch import nn

from mompo_sb3 import MOMPO, Teacher
from mompo_sb3.policies import AutocastCritic, LowPrecisionCritic, ReLU
from mompo_sb3.presets import RETIRED_PRESETS, build_preset_kwargs
from mompo_sb3.runtime import native_bf16
from mompo_sb3.teachers import TeacherLoadError
from mompo_teachers.train import evaluate

NETS = dict(net_arch=dict(pi=[32, 32], qf=[32, 32]), squash_actions=True)


def sac_networks(torso="relu", actor_heads="sac", **kwargs):
    options = dict(
        seed=0, action_penalty_epsilon=None, reparam_weight=1.0, task_fit=False, entropy_coef="auto", soft_target=True,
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
    model = sac_networks(bf16_target=True, policy_kwargs={**NETS, "torso": "relu"})  # one categorical MLP critic
    assert isinstance(model._low_precision_critic(), AutocastCritic)
    assert isinstance(small_model(seed=0, bf16_target=True)._low_precision_critic(), LowPrecisionCritic)
    model.learn(120)
    features, actions = th.randn(16, 3), th.rand(4, 16, 1) * 2 - 1
    with th.no_grad():
        reference = model.critic_target.forward_samples(features, actions)
    fast = model._low_precision_critic()(features, actions)
    th.testing.assert_close(fast, reference, atol=3e-2, rtol=3e-2)


def run_script_overrides(name: str) -> dict:
    """The ``--set`` overrides of a recorded humanoid run's command (docs/results/humanoid-stand/scripts/)."""
    from mompo_teachers.train import parse_overrides

    script = (Path(__file__).parents[1] / "docs/results/humanoid-stand/scripts" / name).read_text()
    items = re.findall(r"--set (?:'([^']+)'|(\S+))", script)
    return parse_overrides([quoted or plain for quoted, plain in items])


@pytest.mark.docs
def test_small_budget_sac_preset_is_run_26s_command():
    """``small-budget-sac`` is ``small-budget`` with run 26's ``--set`` overrides, up to the categorical support
    (unused by the scalar critics; the preset does not fit it, so it needs no v_min/v_max outside the suite)."""
    recorded, _ = build_preset_kwargs("small-budget", "Pendulum-v1", None, {**run_script_overrides("run26.sh"),
                                                                            "v_min": 0.0, "v_max": 1.0})  # fmt: skip
    preset, _ = build_preset_kwargs("small-budget-sac", "Pendulum-v1", None, {})
    unused = {"v_min", "v_max"}
    assert {k: v for k, v in recorded.items() if k not in unused} == preset
    assert (
        RETIRED_PRESETS["small-budget-sac"][0].env_kwargs
        == RETIRED_PRESETS["small-budget"][0].env_kwargs
        == {"action_repeat": 2}
    )


def _teacher_command(task: str) -> tuple[str, dict]:
    """The preset and the ``--set`` overrides of a shipped teacher's recorded command (teachers/zoo/<task>.json)."""
    import json
    import shlex

    from mompo_teachers.train import parse_overrides

    record = json.loads((Path(__file__).parents[1] / "teachers/zoo" / f"{task}.json").read_text())
    words = shlex.split(record["command"])
    assert record["preset"] == words[words.index("--preset") + 1]
    return record["preset"], parse_overrides([words[i + 1] for i, word in enumerate(words) if word == "--set"])


@pytest.mark.docs
@pytest.mark.parametrize("source", ["run39.sh", "run41.sh", "run42.sh"])
def test_small_budget_simba_preset_is_runs_39_to_42s_command(source):
    """``small-budget-simba`` is ``small-budget-sac`` with the ``--set`` overrides of humanoid runs 39, 41 and 42 (run
    41 trained the stand teacher shipped from the twelfth session to the eighteenth): one word for that configuration."""
    overrides = run_script_overrides(source)
    assert overrides  # the recorded command does change the preset
    recorded, _ = build_preset_kwargs("small-budget-sac", "Pendulum-v1", None, overrides)
    preset, _ = build_preset_kwargs("small-budget-simba", "Pendulum-v1", None, {})
    assert recorded == preset
    assert RETIRED_PRESETS["small-budget-simba"][0].env_kwargs == {"action_repeat": 2}


@pytest.mark.docs
@pytest.mark.parametrize("source", ["run46.sh", "humanoid-stand teacher"])
def test_small_budget_simba_narrow_preset_is_the_stand_teacher_s_command(source):
    """``small-budget-simba-narrow`` is ``small-budget-simba`` with the ``--set`` overrides of humanoid run 46
    (run46.sh) and of the shipped stand teacher's recorded command (run 46's model): one word for the configuration
    that trained it."""
    if source.endswith("teacher"):
        base, overrides = _teacher_command("humanoid-stand")
        assert base == "small-budget-simba"
    else:
        overrides = run_script_overrides(source)
    assert overrides["train_freq"] == 1 and overrides["policy_kwargs"]
    recorded, _ = build_preset_kwargs("small-budget-simba", "Pendulum-v1", None, overrides)
    preset, _ = build_preset_kwargs("small-budget-simba-narrow", "Pendulum-v1", None, {})
    assert recorded == preset
    assert RETIRED_PRESETS["small-budget-simba-narrow"][0].env_kwargs == {"action_repeat": 2}


@pytest.mark.docs
def test_small_budget_simba_narrow_e2_preset_is_run_59s_command():
    """``small-budget-simba-narrow-e2`` is ``small-budget-simba-narrow`` with humanoid run 59's ``--set`` override
    (run59.sh: the residual block's expansion 2), and builds that block (128 -> 256 -> 128) in both critics."""
    overrides = run_script_overrides("run59.sh")
    assert overrides["policy_kwargs"]["critic_encoder"]["expansion"] == 2
    recorded, _ = build_preset_kwargs("small-budget-simba-narrow", "Pendulum-v1", None, overrides)
    preset, _ = build_preset_kwargs("small-budget-simba-narrow-e2", "Pendulum-v1", None, {})
    assert recorded == preset
    assert RETIRED_PRESETS["small-budget-simba-narrow-e2"][0].env_kwargs == {"action_repeat": 2}
    model = MOMPO.preset("small-budget-simba-narrow-e2", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000)
    members = list(model.policy.critic.members)
    assert len(members) == 2
    for member in members:
        (block,) = member.blocks
        assert (member.embed.out_features, block.up.out_features, block.down.out_features) == (128, 256, 128)
        assert member.action_input == "encoder"
    assert model.train_freq.frequency == 1 and model.policy.obs_normalizer is not None


@pytest.mark.docs
@pytest.mark.parametrize("source", ["run64.sh", "run70.sh"])
def test_small_budget_simba_narrow_e2_rscale_preset_is_runs_64_and_70s_command(source):
    """``small-budget-simba-narrow-e2-rscale`` is ``small-budget-simba-narrow-e2`` with humanoid runs 64 and 70's
    ``--set`` override (``reward_scale="auto"``), and the model it builds scales its rewards from the buffer."""
    overrides = run_script_overrides(source)
    assert overrides == {"reward_scale": "auto"}
    recorded, _ = build_preset_kwargs("small-budget-simba-narrow-e2", "Pendulum-v1", None, overrides)
    preset, _ = build_preset_kwargs("small-budget-simba-narrow-e2-rscale", "Pendulum-v1", None, {})
    assert recorded == preset
    assert RETIRED_PRESETS["small-budget-simba-narrow-e2-rscale"][0].env_kwargs == {"action_repeat": 2}
    model = MOMPO.preset("small-budget-simba-narrow-e2-rscale", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000)
    assert model.reward_scale == "auto" and model.policy.critic_type == "scalar"
    e2 = MOMPO.preset("small-budget-simba-narrow-e2", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000)
    assert e2.reward_scale is None
    assert [p.shape for p in model.policy.parameters()] == [p.shape for p in e2.policy.parameters()]


def test_small_budget_simba_narrow_preset_builds_two_width_128_critics():
    model = MOMPO.preset("small-budget-simba-narrow", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000)
    members = list(model.policy.critic.members)
    assert len(members) == 2 and all(m.action_input == "encoder" and m.embed.out_features == 128 for m in members)
    assert model.train_freq.frequency == 1 and model.policy.obs_normalizer is not None


def test_small_budget_simba_preset_builds_simba_s_critic_in_fp32():
    model = MOMPO.preset("small-budget-simba", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000, seed=0)
    policy = model.policy
    assert model.get_env().envs[0].unwrapped.action_repeat == 2
    assert policy.obs_normalizer is not None and (policy.critic_type, policy.n_critics) == ("scalar", 2)
    members = list(policy.critic.members)
    assert len(members) == 2 and all(m.action_input == "encoder" and m.embed.in_features == 4 + 2 for m in members)
    assert model.bf16_target is False and model.bf16_critic is False and model.compile_update
    # a keyword beside the preset still wins over it
    other = MOMPO.preset("small-budget-simba", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000,
                         policy_kwargs={"normalize_observations": False})  # fmt: skip
    assert other.policy.obs_normalizer is None and other.policy.critic.members[0].action_input == "encoder"


def test_small_budget_sac_preset_builds_its_options():
    model = MOMPO.preset("small-budget-sac", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000, seed=0)
    assert model.get_env().envs[0].unwrapped.action_repeat == 2
    policy = model.policy
    assert (policy.torso, policy.actor_heads, policy.critic_type, policy.n_critics) == ("relu", "sac", "scalar", 2)
    assert policy.obs_normalizer is None and policy.squash_actions
    assert (model.bootstrap_policy, model.n_action_samples, model.task_fit, model.soft_target) == ("online", 2, False, True)
    assert model.compile_update and model.train_freq.frequency == 2
    assert model.bf16_target_request == model.bf16_critic_request == "auto"  # bf16 where the CPU has it natively
    assert model.bf16_target == model.bf16_critic == native_bf16(model.device)


@pytest.mark.slow
@pytest.mark.usefixtures("one_torch_thread")  # the threshold was checked at 1 thread
def test_small_budget_sac_preset_learns_pendulum():
    """CI-sized learning check of the ``small-budget-sac`` preset (humanoid run 26's recipe) on Pendulum-v1, with
    smaller networks, one update per step, fp32 and no compilation (on networks this small the speed options cost
    more than they save): >= -300 after 6k steps (-124.4 on the seeded evaluation, 2026-12-24). It stands for run
    23's recipe as well (the scalar critics, ``task_fit=False`` and the learned entropy it shares), whose own
    Pendulum check it replaced (CI time)."""
    model = MOMPO.preset(
        "small-budget-sac", "MlpPolicy", "Pendulum-v1", seed=0, learning_starts=1000, train_freq=1,
        compile_update=False, bf16_target=False, bf16_critic=False,
        policy_kwargs=dict(net_arch=dict(pi=[64, 64], qf=[128, 128])),
    )  # fmt: skip
    assert (model.bootstrap_policy, model.policy.torso, model.policy.actor_heads) == ("online", "relu", "sac")
    model.learn(6000)
    mean_return = evaluate(model, "Pendulum-v1", episodes=10, seed=0)["return_mean"]
    assert mean_return >= -300, mean_return


@pytest.mark.slow
@pytest.mark.usefixtures("one_torch_thread")  # the threshold was checked at 1 thread
def test_small_budget_simba_narrow_preset_learns_pendulum():
    """CI-sized learning check of the ``small-budget-simba-narrow`` preset (the stand teacher's since run 46): its
    critic as it is (width 128, expansion 4, a 128 head, the action at its input), its one update per agent step,
    with a smaller actor and no compilation: >= -300 after 6k steps (-120.7 when the check was written, -161.1 on
    2026-12-22, unseeded evaluation; -124.3 on the seeded one, 2026-12-24). It stands for ``small-budget-simba`` as
    well (the same levers: observation normalisation, SimBa's critic with the action at its input, fp32; only the
    widths and the update ratio differ), whose own Pendulum check it replaced (CI time)."""
    model = MOMPO.preset(
        "small-budget-simba-narrow", "MlpPolicy", "Pendulum-v1", seed=0, learning_starts=1000, compile_update=False,
        policy_kwargs=dict(net_arch=dict(pi=[64, 64], qf=[128])),
    )  # fmt: skip
    assert model.train_freq.frequency == 1 and model.policy.critic.members[0].embed.out_features == 128
    assert model.policy.obs_normalizer is not None and model.policy.critic.members[0].action_input == "encoder"
    assert not (model.bf16_target or model.bf16_critic)
    model.learn(6000)
    mean_return = evaluate(model, "Pendulum-v1", episodes=10, seed=0)["return_mean"]
    assert mean_return >= -300, mean_return
