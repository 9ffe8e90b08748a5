"""The small-budget levers: observation normalisation, the state-encoding critic, action repeat, presets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from helpers import params_of, same_params, small_model

import mompo_envs  # noqa: F401
from mompo_sb3 import MOMPO, Teacher
from mompo_sb3.policies import EncodedCritic, ObservationNormalizer
from mompo_sb3.presets import PRESETS, get_preset
from mompo_sb3.runtime import native_bf16
from mompo_teachers.train import evaluate

ENCODED = dict(
    normalize_observations=True,
    critic_encoder={"width": 32, "blocks": 2, "expansion": 2},
    net_arch=dict(pi=[32, 32], qf=[32]),
)


# ------------------------------------------------------------------ observation normalisation
def test_normalizer_matches_numpy_statistics_and_is_the_identity_before_updates():
    rng = np.random.default_rng(0)
    norm = ObservationNormalizer((3,), clip=5.0)
    x = th.tensor([[1.0, -2.0, 30.0]])
    assert th.allclose(norm(x), x.clamp(-5, 5))
    batches = [rng.normal([1.0, -3.0, 100.0], [0.5, 2.0, 10.0], size=(n, 3)) for n in (1, 7, 50, 200)]
    for batch in batches:
        norm.update(batch)
    data = np.concatenate(batches)
    np.testing.assert_allclose(norm.mean.numpy(), data.mean(axis=0), rtol=1e-6)
    np.testing.assert_allclose(norm.var.numpy(), data.var(axis=0), rtol=1e-5)
    assert float(norm.count) == len(data)
    out = norm(th.as_tensor(data, dtype=th.float32))
    np.testing.assert_allclose(out.mean(dim=0).numpy(), 0.0, atol=1e-4)
    np.testing.assert_allclose(out.std(dim=0, unbiased=False).numpy(), 1.0, atol=1e-4)
    norm.update(np.array([[np.nan, 0.0, 0.0]]))  # a NaN observation is not folded in
    assert float(norm.count) == len(data)


def test_normalizer_updates_while_learning_only_and_is_frozen_at_prediction():
    model = small_model(seed=0, policy_kwargs=ENCODED)
    model.learn(120)
    norm = model.policy.obs_normalizer
    assert float(norm.count) == 120
    before = (norm.mean.clone(), norm.var.clone())
    obs = np.random.default_rng(1).uniform(-1, 1, (4, 3)).astype(np.float32)
    model.predict(obs, deterministic=True)
    from stable_baselines3.common.evaluation import evaluate_policy

    evaluate_policy(model, model.get_env(), n_eval_episodes=1)
    assert th.equal(norm.mean, before[0]) and th.equal(norm.var, before[1])


def test_normalizer_statistics_save_and_load(tmp_path):
    model = small_model(seed=0, policy_kwargs=ENCODED)
    model.learn(150)
    model.save(tmp_path / "m")
    loaded = MOMPO.load(tmp_path / "m", env=gym.make("Pendulum-v1"))
    assert same_params(params_of(model), params_of(loaded))
    assert float(loaded.policy.obs_normalizer.count) == 150
    obs = np.random.default_rng(0).uniform(-1, 1, (5, 3)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    # Training on after the load continues the running statistics from the saved ones.
    loaded.learn(20, reset_num_timesteps=False)
    assert float(loaded.policy.obs_normalizer.count) == 170


def test_normalizer_of_the_wrong_shape_is_refused_naming_both_shapes():
    model = small_model(seed=0, policy_kwargs=ENCODED)
    state = model.policy.state_dict()
    state["obs_normalizer.mean"] = th.zeros(5)
    with pytest.raises(ValueError, match=r"obs_normalizer.mean.*\(5,\).*\(3,\)"):
        model.policy.load_state_dict(state)


def test_teacher_from_a_normalised_model_has_the_models_log_density(tmp_path):
    model = small_model(seed=0, policy_kwargs=ENCODED)
    model.learn(200)
    norm = model.policy.obs_normalizer
    assert float(norm.var.min()) != 1.0  # the statistics are not the identity
    model.save(tmp_path / "t")
    teacher = Teacher.load(tmp_path / "t.zip")
    obs = th.as_tensor(np.random.default_rng(2).uniform(-1, 1, (16, 3)), dtype=th.float32)
    actions = th.rand(6, 16, 1) * 2 - 1
    mean, stddev = model.policy.distribution(obs)
    from mompo_sb3.losses import gaussian_log_prob

    expected = gaussian_log_prob(actions, mean, stddev)
    th.testing.assert_close(teacher.log_prob(obs, actions), expected.detach(), rtol=1e-5, atol=1e-5)
    # And the statistics matter: without them the density differs.
    teacher.obs_mean.zero_()
    teacher.obs_std.fill_(1.0)
    teacher.clip_obs = float("inf")
    assert not th.allclose(teacher.log_prob(obs, actions), expected.detach(), atol=1e-3)


def test_teacher_with_statistics_of_the_wrong_shape_is_a_load_error(tmp_path):
    import io
    import zipfile

    from mompo_sb3 import TeacherLoadError

    model = small_model(seed=0, policy_kwargs=ENCODED)
    model.save(tmp_path / "t")
    with zipfile.ZipFile(tmp_path / "t.zip") as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    state = th.load(io.BytesIO(entries["policy.pth"]), weights_only=True)
    state["obs_normalizer.var"] = th.ones(4)
    buffer = io.BytesIO()
    th.save(state, buffer)
    entries["policy.pth"] = buffer.getvalue()
    with zipfile.ZipFile(tmp_path / "bad.zip", "w") as archive:
        for name, content in entries.items():
            archive.writestr(name, content)
    with pytest.raises(TeacherLoadError, match=r"obs_normalizer.var has shape \(4,\)"):
        Teacher.load(tmp_path / "bad.zip")


# ------------------------------------------------------------------ the state-encoding critic
def test_encoded_critic_over_samples_equals_a_reference_evaluation_per_action():
    th.manual_seed(0)
    critic = EncodedCritic(features_dim=7, action_dim=3, head_arch=[16, 12], n_heads=2, n_atoms=11, width=8,
                           blocks=2, expansion=2)  # fmt: skip
    for p in critic.parameters():  # non-trivial weights everywhere (the logits start near zero)
        p.data.normal_(0.0, 0.5)
    features, actions = th.randn(5, 7), th.randn(4, 5, 3) * 1.5
    out = critic.forward_samples(features, actions)
    assert out.shape == (4, 5, 2, 11)
    for n in range(4):
        for b in range(5):  # one state-action pair at a time, from scratch
            z = critic.encode(features[b : b + 1])
            x = th.cat([z, actions[n, b : b + 1].clamp(-1, 1)], dim=-1)
            w = th.cat([critic.head_state.weight, critic.head_action.weight], dim=1)
            hidden = th.nn.functional.elu(critic.head_norm(x @ w.t() + critic.head_state.bias))
            reference = critic.logits(critic.head_torso(hidden)).view(2, 11)
            th.testing.assert_close(out[n, b], reference, rtol=1e-5, atol=1e-5)
    th.testing.assert_close(out, critic(features.expand(4, 5, 7), actions), rtol=1e-6, atol=1e-6)


def test_encoded_critic_with_the_action_at_the_encoder_input_is_simba_s_critic():
    """``action_input="encoder"``: logits = head(encode(concat(s, clip(a)))), the action through every block; over N
    samples each pair runs the whole critic, equal to one pair at a time."""
    th.manual_seed(0)
    critic = EncodedCritic(features_dim=7, action_dim=3, head_arch=[16], n_heads=1, n_atoms=1, width=8, blocks=2,
                           expansion=2, action_input="encoder")  # fmt: skip
    assert critic.head_action is None and critic.embed.in_features == 10
    for p in critic.parameters():
        p.data.normal_(0.0, 0.5)
    features, actions = th.randn(5, 7), th.randn(4, 5, 3) * 1.5
    out = critic.forward_samples(features, actions)
    assert out.shape == (4, 5, 1, 1)
    for n in range(4):
        for b in range(5):
            z = critic.encode(th.cat([features[b : b + 1], actions[n, b : b + 1].clamp(-1, 1)], dim=-1))
            hidden = th.nn.functional.elu(critic.head_norm(critic.head_state(z)))
            th.testing.assert_close(out[n, b], critic.logits(critic.head_torso(hidden)).view(1, 1), rtol=1e-5, atol=1e-5)
    action = (th.rand(5, 3) * 1.6 - 0.8).requires_grad_(True)  # inside the clip: the action's gradient reaches it
    (grad,) = th.autograd.grad(critic(features, action).sum(), action)
    assert grad.abs().min() > 0


def test_action_input_option_builds_learns_and_round_trips(tmp_path):
    kwargs = dict(critic_encoder={"width": 16, "blocks": 1, "expansion": 2, "action_input": "encoder"},
                  net_arch=dict(pi=[16], qf=[16]))  # fmt: skip
    model = small_model(policy_kwargs=kwargs)
    assert model.policy.critic.action_input == "encoder"
    model.learn(200)
    model.save(tmp_path / "m.zip")
    loaded = MOMPO.load(tmp_path / "m.zip")
    assert loaded.policy.critic.action_input == "encoder" and same_params(params_of(model), params_of(loaded))
    with pytest.raises(ValueError, match=r"action_input must be 'head' or 'encoder', got 'input'"):
        small_model(policy_kwargs={**kwargs, "critic_encoder": {"width": 16, "action_input": "input"}})


def test_bf16_target_of_the_encoded_critic_is_close_to_fp32():
    from mompo_sb3.policies import AutocastCritic

    th.manual_seed(0)
    critic = EncodedCritic(7, 3, [32], n_heads=1, n_atoms=21, width=32, blocks=1)
    for p in critic.parameters():
        p.data.normal_(0.0, 0.2)
    features, actions = th.randn(16, 7), th.rand(5, 16, 3) * 2 - 1
    atoms = th.linspace(0, 10, 21)
    q32 = th.softmax(critic.forward_samples(features, actions), -1) @ atoms
    q16 = th.softmax(AutocastCritic(critic)(features, actions), -1) @ atoms
    assert float((q32 - q16).abs().max().detach()) < 0.1  # bf16 keeps ~3 significant digits


@pytest.mark.parametrize("encoder", [None, {"width": 16, "blocks": 1, "expansion": 2}])
def test_symlog_critics_start_near_zero_and_linear_paper_critic_stays_uniform(encoder):
    """With symlog atoms both critics start with Q ~ 0 (mass on the atom nearest 0); the paper's linear
    support keeps its uniform start (Q = the middle of the support)."""
    env = gym.make("mompo/point_mass-origin-v0")
    obs, actions = th.randn(6, 4), th.rand(6, 2) * 2 - 1
    for spacing, expected in (("symlog", (0.0, 0.05)), ("linear", (49.9, 50.1))):
        if encoder is not None and spacing == "linear":
            continue  # the encoded critic always starts near 0
        model = MOMPO("MlpPolicy", env, learning_starts=10,
                      policy_kwargs=dict(atom_spacing=spacing, v_min=0.0, v_max=100.0, critic_encoder=encoder, net_arch=dict(pi=[16], qf=[16])))  # fmt: skip
        with th.no_grad():
            q = th.softmax(model.critic(obs, actions), -1) @ model.policy.atoms
        assert expected[0] <= float(q.min()) and float(q.max()) <= expected[1], (spacing, encoder, q)


def test_bad_critic_encoder_is_named():
    with pytest.raises(ValueError, match="critic_encoder"):
        small_model(policy_kwargs=dict(critic_encoder={"width": 8, "depth": 2}))
    with pytest.raises(ValueError, match="normalize_observations needs a Box"):
        MOMPO("MultiInputPolicy", _DictEnv(), n_steps=1, policy_kwargs=dict(normalize_observations=True))


class _DictEnv(gym.Env):
    observation_space = gym.spaces.Dict({"a": gym.spaces.Box(-1, 1, (2,), np.float32)})
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


# ------------------------------------------------------------------ action repeat
def test_action_repeat_sums_rewards_and_keeps_the_trajectory():
    plain = gym.make("mompo/point_mass-origin-v0")
    repeated = gym.make("mompo/point_mass-origin-v0", action_repeat=3)
    plain.reset(seed=4)
    repeated.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(10):
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        total = 0.0
        for _ in range(3):
            obs, reward, *_, info = plain.step(action)
            total += reward
        obs_r, reward_r, terminated, truncated, info_r = repeated.step(action)
        np.testing.assert_array_equal(obs, obs_r)
        assert reward_r == pytest.approx(total, rel=1e-12)
        assert info_r == info and not terminated and not truncated


def test_action_repeat_counts_the_time_limit_in_control_steps():
    env = gym.make("mompo/point_mass-origin-v0", action_repeat=3)
    env.reset(seed=0)
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
        assert not terminated
        steps += 1
    assert steps == 334  # ceil(1000 / 3): the last repeat stops at control step 1000
    assert env.unwrapped._control_steps == 1000


def test_action_repeat_stops_at_termination_inside_the_repeat():
    plain = gym.make("mompo/humanoid-walk-upright-terminating-v0")
    plain.reset(seed=1)
    n = 0
    while True:  # zero action: the humanoid falls and the episode terminates
        n += 1
        *_, terminated, truncated, _ = plain.step(np.zeros(21, np.float32))
        if terminated:
            break
    repeat = 7 if n % 7 else 6  # a repeat that does not divide n: termination falls inside it
    env = gym.make("mompo/humanoid-walk-upright-terminating-v0", action_repeat=repeat)
    env.reset(seed=1)
    agent_steps = 0
    while True:
        agent_steps += 1
        *_, terminated, truncated, _ = env.step(np.zeros(21, np.float32))
        if terminated:
            break
    assert agent_steps == -(-n // repeat)
    assert env.unwrapped._control_steps == n  # it stopped at the terminating control step


@pytest.mark.parametrize("value", [0, -1, 1.5, "2", True])
def test_bad_action_repeat_is_named(value):
    with pytest.raises(ValueError, match=r"action_repeat must be an integer >= 1.*" + repr(value).replace(".", r"\.")):
        gym.make("mompo/point_mass-origin-v0", action_repeat=value)


def test_action_repeat_default_keeps_parity_attributes():
    env = gym.make("mompo/humanoid-stand-v0")
    assert env.unwrapped.action_repeat == 1
    assert env.unwrapped.max_control_steps == 1000


# ------------------------------------------------------------------ presets
def test_unknown_preset_is_named():
    with pytest.raises(ValueError, match=r"unknown MOMPO preset 'fast-humanoid'.*humanoid-sac"):
        MOMPO.preset("fast-humanoid", "MlpPolicy", "Pendulum-v1")
    with pytest.raises(ValueError, match="unknown MOMPO preset"):
        get_preset(None)


def test_at_most_four_presets_each_documented_and_retired_names_warn_once(recwarn):
    """The presets to choose from are few, each with its description; a retired name still builds what it named
    (the shipped teachers' commands reproduce), warning once with the preset to use instead."""
    from mompo_sb3 import presets

    assert set(PRESETS) == {"paper", "humanoid-teachers", "humanoid-sac"} and len(PRESETS) <= 4
    assert all(p.description and p.name == name for name, p in PRESETS.items())
    for name in PRESETS:
        assert f"``{name}``" in presets.__doc__
    presets._WARNED.clear()
    with pytest.warns(FutureWarning, match="'small-budget-simba-narrow-e2-rscale' is retired: it is 'humanoid-sac'"):
        same = get_preset("small-budget-simba-narrow-e2-rscale")
    assert same.kwargs == PRESETS["humanoid-sac"].kwargs
    with pytest.warns(FutureWarning, match="'small-budget-sac' is retired .*; use 'humanoid-sac'"):
        old = get_preset("small-budget-sac")
    assert old.kwargs != PRESETS["humanoid-sac"].kwargs  # the old configuration, not the replacement's
    recwarn.clear()
    get_preset("small-budget-sac")  # once per name
    assert not [w for w in recwarn if issubclass(w.category, FutureWarning)]


def test_small_budget_preset_builds_its_env_and_fits_the_support():
    model = MOMPO.preset("small-budget", "MlpPolicy", "mompo/point_mass-origin-v0", buffer_size=1000, seed=0)
    env = model.get_env().envs[0].unwrapped
    assert env.action_repeat == 2
    assert (model.v_min, model.n_atoms) == (0.0, 101)
    assert model.v_max == pytest.approx(2 / (1 - 0.99))
    assert isinstance(model.critic, EncodedCritic) and model.policy.obs_normalizer is not None
    assert model.compile == "update" and model.bf16_target_request == model.bf16_critic_request == "auto"
    assert model.bf16_target == model.bf16_critic == native_bf16(model.device)  # bf16 where the CPU has it natively
    atoms = model.policy.atoms
    assert model.policy.atom_spacing == "symlog" and float(atoms[1] - atoms[0]) < 0.01 and float(atoms[-1]) == 200.0
    # overrides win; policy_kwargs merge key by key
    model = MOMPO.preset("small-budget", "MlpPolicy", "mompo/point_mass-origin-v0", env_kwargs={"action_repeat": 1},
                         gamma=0.9, policy_kwargs={"normalize_observations": False}, buffer_size=1000)  # fmt: skip
    assert model.v_max == pytest.approx(1 / (1 - 0.9))
    assert model.policy.obs_normalizer is None and isinstance(model.critic, EncodedCritic)
    assert PRESETS["paper"].kwargs == {}


def test_small_budget_preset_outside_the_suite_needs_a_support():
    with pytest.raises(ValueError, match="pass policy_kwargs v_min and v_max"):
        MOMPO.preset("small-budget", "MlpPolicy", "Pendulum-v1")
    with pytest.raises(ValueError, match="env_kwargs"):
        MOMPO.preset(
            "small-budget",
            "MlpPolicy",
            "Pendulum-v1",
            env_kwargs={"action_repeat": 2},
            policy_kwargs={"v_min": -1, "v_max": 0},
        )


@pytest.mark.slow
@pytest.mark.usefixtures("one_torch_thread")  # the threshold was checked at 1 thread
def test_small_budget_preset_learns_pendulum():
    """The preset's levers together (normaliser, encoded critic, symlog support, bf16 target and
    critic where the CPU has native bf16, fp32 elsewhere) learn Pendulum. n-step 1 and lr 3e-4 as in the CI Pendulum check: with the paper's
    n-step 5 and lr 1e-4 (the preset keeps them) MOMPO needs more than 8k steps here (-1396
    measured), with or without the levers; with these two it reached -189 in 8k steps. Evaluated on seeded start states (``mompo_teachers.train.evaluate``,
    seed 0, 10 episodes: -142.4 on 2026-12-24): the same model's unseeded 5-episode evaluations read -151.8 to -278.9, and once -405.5 in CI."""
    model = MOMPO.preset(
        "small-budget", "MlpPolicy", "Pendulum-v1", seed=0, n_steps=1, learning_rate=3e-4,
        policy_kwargs=dict(critic_encoder={"width": 64, "blocks": 1, "expansion": 2}, net_arch=dict(pi=[64, 64], qf=[64]),
                           v_min=-1700.0, v_max=0.0),
        compile="none", learning_starts=500, batch_size=64, train_freq=1, buffer_size=20_000,
        target_update_period=50, n_action_samples=8,
    )  # fmt: skip
    assert model.policy.atom_spacing == "symlog" and model.policy.obs_normalizer is not None
    assert model.bf16_critic == native_bf16(model.device)  # the preset as this machine gives it ("auto")
    model.learn(8000)
    mean_return = evaluate(model, "Pendulum-v1", episodes=10, seed=0)["return_mean"]
    assert mean_return > -400, mean_return
