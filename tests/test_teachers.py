"""Teachers: safe loading, exact log-densities, composition, and teacher objectives in MOMPO."""

from __future__ import annotations

import base64
import json
import pickle
import subprocess
import sys
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from helpers import SMALL
from stable_baselines3 import PPO, SAC, TD3

import mompo_envs  # noqa: F401
from mompo_sb3 import MOMPO, SwitchingTeacher, Teacher, TeacherLoadError
from mompo_sb3.losses import learned_epsilon_estep, learned_epsilon_objective
from mompo_sb3.teachers import TeacherObjective


@pytest.fixture(scope="module")
def zips(tmp_path_factory):
    folder = tmp_path_factory.mktemp("teachers")
    paths = {}
    sac = SAC("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[16, 16]), seed=0)
    sac.learn(300)
    sac.save(folder / "sac")
    paths["sac"] = (folder / "sac.zip", sac)
    ppo = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[16, 16]), n_steps=64, batch_size=32, seed=0)
    ppo.learn(128)
    ppo.save(folder / "ppo")
    paths["ppo"] = (folder / "ppo.zip", ppo)
    mompo = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    mompo.learn(100)
    mompo.save(folder / "mompo")
    paths["mompo"] = (folder / "mompo.zip", mompo)
    td3 = TD3("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[16, 16]), seed=0)
    td3.save(folder / "td3")
    paths["td3"] = (folder / "td3.zip", td3)
    return paths


def source_log_prob(kind, model, obs, actions):
    with th.no_grad():
        if kind == "sac":
            mean, log_std, _ = model.actor.get_action_dist_params(obs)
            return model.actor.action_dist.proba_distribution(mean, log_std).log_prob(actions)
        if kind == "ppo":
            return model.policy.get_distribution(obs).log_prob(actions)
        mean, std = model.policy.distribution(obs)
        return th.distributions.Normal(mean, std).log_prob(actions).sum(-1)


@pytest.mark.parametrize("kind", ["sac", "ppo", "mompo"])
def test_log_prob_matches_the_source_policy(zips, kind):
    path, model = zips[kind]
    teacher = Teacher.load(path)
    gen = th.Generator().manual_seed(0)
    obs = th.randn(64, 3, generator=gen)
    actions = th.rand(64, 1, generator=gen) * 1.8 - 0.9
    expected = source_log_prob(kind, model, obs, actions)
    assert th.allclose(teacher.log_prob(obs, actions), expected, atol=1e-5), kind
    batched = teacher.log_prob(obs, actions.unsqueeze(0).expand(5, -1, -1))
    assert batched.shape == (5, 64) and th.allclose(batched[3], expected, atol=1e-5)
    assert not any(p.requires_grad for p in teacher.parameters())


def test_deterministic_policies_are_refused(zips):
    with pytest.raises(TeacherLoadError, match="deterministic; KL.*undefined"):
        Teacher.load(zips["td3"][0])


def test_missing_and_corrupt_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        Teacher.load(tmp_path / "nothing.zip")
    (tmp_path / "bad.zip").write_bytes(b"not a zip")
    with pytest.raises(TeacherLoadError, match="not a valid zip"):
        Teacher.load(tmp_path / "bad.zip")
    with zipfile.ZipFile(tmp_path / "empty.zip", "w") as archive:
        archive.writestr("hello", "x")
    with pytest.raises(TeacherLoadError, match="not an SB3 model zip"):
        Teacher.load(tmp_path / "empty.zip")


class _Exploit:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))  # creating the file proves the pickle ran


def test_malicious_zip_does_not_execute(zips, tmp_path):
    source, _ = zips["sac"]
    marker = tmp_path / "pwned"
    planted = tmp_path / "planted.zip"
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(planted, "w") as out:
        for item in original.namelist():
            payload = original.read(item)
            if item == "data":
                data = json.loads(payload)
                data["policy_class"][":serialized:"] = base64.b64encode(pickle.dumps(_Exploit(str(marker)))).decode()
                data["observation_space"][":serialized:"] = data["policy_class"][":serialized:"]
                payload = json.dumps(data).encode()
            out.writestr(item, payload)
    teacher = Teacher.load(planted)
    assert not marker.exists()
    assert teacher.kind == "sac"
    # The planted pickle is live: SB3's own loader runs it (in a subprocess, to keep this one clean).
    code = f"from stable_baselines3 import SAC\ntry:\n    SAC.load({str(planted)!r})\nexcept Exception:\n    pass\n"
    subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, timeout=120)
    assert marker.exists()


def test_space_mismatch_names_both_shapes(zips):
    with pytest.raises(ValueError, match=r"observation space has shape \(3,\), the learner's env \(4,\)"):
        MOMPO("MlpPolicy", "mompo/point_mass-origin-v0", teachers=[zips["sac"][0]], **SMALL)


def test_vecnormalize_statistics(zips):
    teacher = Teacher.load(zips["mompo"][0])
    obs = th.randn(8, 3)
    plain = teacher.log_prob(obs * 2 + 1, th.zeros(8, 1))
    teacher.with_vecnormalize(np.ones(3), np.full(3, 4.0 - 1e-8), clip_obs=100.0)
    # (obs * 2 + 1 - mean 1) / sqrt(var 4) = obs: the normalised teacher sees the raw teacher's inputs.
    normalised = Teacher.load(zips["mompo"][0]).log_prob(obs, th.zeros(8, 1))
    assert th.allclose(teacher.log_prob(obs * 2 + 1, th.zeros(8, 1)), normalised, atol=1e-5)
    assert not th.allclose(plain, normalised)
    # clip_obs bounds the normalised observation, as VecNormalize does.
    teacher.with_vecnormalize(np.zeros(3), np.ones(3) - 1e-8, clip_obs=0.5)
    huge = th.full((8, 3), 50.0)
    clipped = Teacher.load(zips["mompo"][0]).log_prob(th.full((8, 3), 0.5), th.zeros(8, 1))
    assert th.allclose(teacher.log_prob(huge, th.zeros(8, 1)), clipped, atol=1e-5)
    with pytest.raises(ValueError, match="shapes"):
        teacher.with_vecnormalize(np.zeros(2), np.ones(2))


def test_switching_teacher_picks_per_state(zips):
    sac, ppo = Teacher.load(zips["sac"][0]), Teacher.load(zips["ppo"][0])
    switching = SwitchingTeacher(feature_index=2, threshold=0.0, below=sac, above=ppo)
    obs = th.randn(100, 3)
    actions = th.rand(100, 1) * 1.8 - 0.9
    expected = th.where(obs[:, 2] < 0, sac.log_prob(obs, actions), ppo.log_prob(obs, actions))
    assert th.equal(switching.log_prob(obs, actions), expected)
    assert (obs[:, 2] < 0).any() and (obs[:, 2] >= 0).any()
    with pytest.raises(ValueError, match="outside the observation"):
        SwitchingTeacher(feature_index=7, threshold=0.0, below=sac, above=ppo)


def test_negative_epsilon_means_move_away(zips):
    teacher = Teacher.load(zips["mompo"][0])
    toward = TeacherObjective("toward", teacher, 0.1)
    away = TeacherObjective("away", teacher, -0.1)
    space = gym.make("Pendulum-v1")
    for objective in (toward, away):
        objective.bind(space.observation_space, space.action_space)
    obs, actions = th.randn(4, 3), th.rand(6, 4, 1) * 2 - 1
    assert th.allclose(away.q_values(obs, actions), -toward.q_values(obs, actions))
    assert away.kl_bound == 0.1
    model = MOMPO("MlpPolicy", "Pendulum-v1", teachers={"avoid": zips["mompo"][0]}, teacher_epsilon=-0.05, **SMALL)
    assert model.objectives[-1].sign == -1.0
    with pytest.raises(ValueError, match=r"objective 'avoid' is -5.0; allowed: 0 < \|epsilon\|"):
        MOMPO("MlpPolicy", "Pendulum-v1", teachers={"avoid": zips["mompo"][0]}, teacher_epsilon=-5.0, **SMALL)


def test_model_with_teachers_saves_them(zips, tmp_path):
    import shutil

    copy = tmp_path / "teacher_copy.zip"
    shutil.copy(zips["mompo"][0], copy)
    model = MOMPO("MlpPolicy", "Pendulum-v1", teachers={"t": copy}, teacher_epsilon=0.2, seed=0, **SMALL)
    model.learn(80)
    model.save(tmp_path / "with_teacher")
    copy.unlink()  # loading must not need the teacher file
    loaded = MOMPO.load(tmp_path / "with_teacher", env=gym.make("Pendulum-v1"))
    obs, actions = th.randn(5, 3), th.rand(4, 5, 1) * 2 - 1
    assert th.allclose(loaded.objectives[-1].q_values(obs, actions), model.objectives[-1].q_values(obs, actions))
    loaded.learn(60)
    assert "train/t/kl_q_rel" in loaded.logger.name_to_value


def gaussian_kl(mean_p, std_p, mean_q, std_q):
    return (th.log(std_q / std_p) + (std_p**2 + (mean_p - mean_q) ** 2) / (2 * std_q**2) - 0.5).sum(-1)


@pytest.mark.slow
def test_composition_moves_the_policy_toward_the_teachers(tmp_path):
    """Two hand-set MOMPO teachers on point_mass (one pushes +x, one pushes -y): the KL from the
    learner to each falls during a short run with a tiny task bound."""
    env_id = "mompo/point_mass-origin-v0"
    paths = []
    for name, bias in (("right", [0.8, 0.0]), ("down", [0.0, -0.8])):
        base = MOMPO("MlpPolicy", env_id, seed=1, **SMALL)
        with th.no_grad():
            base.policy.actor.mean_head.bias.copy_(th.tensor(bias))
            base.policy.actor.stddev_head.bias.fill_(-1.0)
        base.save(tmp_path / name)
        paths.append(tmp_path / f"{name}.zip")
    teachers = [Teacher.load(p) for p in paths]
    model = MOMPO("MlpPolicy", env_id, teachers={"right": paths[0], "down": paths[1]}, teacher_epsilon=0.5,
                  epsilon=0.01, seed=0, **{**SMALL, "target_update_period": 5})  # fmt: skip
    obs = th.as_tensor(np.random.default_rng(0).uniform(-0.3, 0.3, (256, 4)), dtype=th.float32)

    def kls():
        with th.no_grad():
            mean, std = model.policy.distribution(obs)
            return [gaussian_kl(mean, std, *t.distribution(obs)).mean().item() for t in teachers]

    before = kls()
    model.learn(1500)
    after = kls()
    print("KL(pi || teacher) before", before, "after", after)
    assert after[0] < 0.5 * before[0] and after[1] < 0.5 * before[1]


def test_learned_epsilon_signal_prefers_the_teacher_that_agrees_with_the_task():
    """The bound's gradient: up for a teacher whose preferred actions have high task Q, down otherwise."""
    gen = th.Generator().manual_seed(0)
    actions = th.randn(20, 64, generator=gen)
    task_q = actions.clone()  # the task prefers large actions
    helpful = -((actions - 2.0) ** 2)  # a teacher centred at +2
    misleading = -((actions + 2.0) ** 2)  # a teacher centred at -2
    epsilons = th.full((64, 2), 0.5, requires_grad=True)
    result = learned_epsilon_estep(th.stack([helpful, misleading]), epsilons)
    objective = learned_epsilon_objective(result.weights, th.softmax(task_q, 0), task_q, n_objectives=3)
    (grad,) = th.autograd.grad(objective, epsilons)
    assert (grad[:, 0] > 0).all() and (grad[:, 1] < 0).all()
    log_q = th.log_softmax(th.stack([helpful, misleading]) / result.temperatures[:, None], dim=1)
    kl = (log_q.exp() * (log_q + np.log(20))).sum(1)
    assert th.allclose(kl, th.full_like(kl, 0.5), atol=1e-3)  # every state meets its own bound


def test_learned_epsilon_model_runs_and_logs(zips):
    model = MOMPO("MlpPolicy", "Pendulum-v1", teachers={"a": zips["mompo"][0], "b": zips["sac"][0]},
                  teacher_epsilon="learned", seed=0, **{**SMALL, "policy_kwargs": {**SMALL["policy_kwargs"], "epsilon_max": 0.5}})  # fmt: skip
    before = model.teacher_epsilons(np.zeros((3, 3), dtype=np.float32))
    np.testing.assert_allclose(before, 0.25, atol=1e-6)
    model.learn(150)
    after = model.teacher_epsilons(np.zeros((3, 3), dtype=np.float32))
    assert after.shape == (3, 2) and (after >= 0).all() and (after <= 0.5).all()
    assert not np.allclose(after, before)
    assert "train/a/epsilon" in model.logger.name_to_value
    action, _ = model.predict(np.zeros(3, dtype=np.float32))
    assert action.shape == (1,)  # the bounds never reach the env
    with pytest.raises(ValueError, match=r"policy_kwargs epsilon_max .* must lie in \(0, log N\) = \(0, 2.079\), got 5.0"):
        MOMPO("MlpPolicy", "Pendulum-v1", teachers=[zips["mompo"][0]], teacher_epsilon="learned",
              **{**SMALL, "policy_kwargs": {**SMALL["policy_kwargs"], "epsilon_max": 5.0}})  # fmt: skip


def test_slim_teacher_zip_loads_as_the_same_teacher(zips, tmp_path):
    import shutil

    from mompo_teachers.train import slim_teacher_zip

    slim = tmp_path / "slim.zip"
    shutil.copy(zips["mompo"][0], slim)
    slim_teacher_zip(slim)
    assert slim.stat().st_size < zips["mompo"][0].stat().st_size
    with zipfile.ZipFile(slim) as archive:
        assert sorted(archive.namelist()) == ["_stable_baselines3_version", "data", "policy.pth"]
    obs, actions = th.randn(16, 3), th.rand(16, 1) * 2 - 1
    assert th.equal(Teacher.load(slim).log_prob(obs, actions), Teacher.load(zips["mompo"][0]).log_prob(obs, actions))


def test_teachers_by_shipped_name_and_unknown_names():
    model = MOMPO("MlpPolicy", "mompo/point_mass-origin-v0", teachers={"x": "point_mass-line-x"}, **SMALL)
    assert model.objectives[-1].name == "x" and model.objectives[-1].teacher.kind == "mompo"
    with pytest.raises(FileNotFoundError, match=r"'no-such-teacher' is neither a file nor a shipped teacher; shipped: \["):
        MOMPO("MlpPolicy", "mompo/point_mass-origin-v0", teachers=["no-such-teacher"], **SMALL)


def test_teacher_stddev_scale_per_action_dimension():
    """with_stddev_scale multiplies the stddev per dimension (the log-density follows) and refuses bad scales."""
    import mompo_teachers

    teacher = mompo_teachers.load("point_mass-line-x")
    obs = th.tensor([[0.1, -0.2, 0.0, 0.0]])
    mean, std = teacher.distribution(obs)
    scaled = mompo_teachers.load("point_mass-line-x").with_stddev_scale([1.0, 10.0])
    mean2, std2 = scaled.distribution(obs)
    assert th.equal(mean, mean2) and th.allclose(std2, std * th.tensor([1.0, 10.0]))
    action = mean + std  # one stddev off the mean on both axes
    expected = th.distributions.Normal(mean2, std2).log_prob(action).sum(-1)
    assert th.allclose(scaled.log_prob(obs, action), expected, atol=1e-5)
    for bad in ([1.0, 2.0, 3.0], [1.0, 0.0], [float("nan"), 1.0]):
        with pytest.raises(ValueError, match="stddev scale .* needs 2 finite values > 0"):
            mompo_teachers.load("point_mass-line-x").with_stddev_scale(bad)


def test_training_evaluation_reports_saturation_and_keeps_an_old_csv_header(tmp_path):
    """``saturated`` counts the mean components outside the bounds; a resumed run's older eval.csv keeps its columns."""
    from mompo_teachers.train import EvalLog, evaluate

    model = MOMPO("MlpPolicy", gym.make("mompo/point_mass-origin-v0"), **SMALL)
    actor = model.policy.actor
    with th.no_grad():  # mean = (2, 0) in every state: one of the two dimensions saturated
        actor.mean_head.weight.zero_()
        actor.mean_head.bias.copy_(th.tensor([2.0, 0.0]))
    result = evaluate(model, "mompo/point_mass-origin-v0", episodes=1, seed=0)
    assert result["saturated"] == 0.5
    with th.no_grad():
        actor.mean_head.bias.copy_(th.tensor([-0.9, 0.5]))
    assert evaluate(model, "mompo/point_mass-origin-v0", episodes=1, seed=0)["saturated"] == 0.0

    old = tmp_path / "eval.csv"
    old.write_text(
        "control_steps,agent_steps,updates,wall_s,return_mean,return_std,q_mean,mc_return\n1,1,0,0.1,0.0,0.0,0.0,0.0\n"
    )
    log = EvalLog("mompo/point_mass-origin-v0", {}, old, eval_freq=10, episodes=1, seed=0, start_time=0.0)
    log.init_callback(model)
    log._on_training_start()
    assert log.fields == list(EvalLog.FIELDS[:-1])  # no "saturated" column appended to an old file
    fresh = EvalLog("mompo/point_mass-origin-v0", {}, tmp_path / "new.csv", eval_freq=10, episodes=1, seed=0, start_time=0.0)
    fresh.init_callback(model)
    fresh._on_training_start()
    assert (tmp_path / "new.csv").read_text().startswith(",".join(EvalLog.FIELDS) + "\n")


def test_train_script_makes_a_sac_teacher(tmp_path):
    """``--algo sac``: SB3's SAC trained, exported under ``--name``, slim, loadable as a (squashed) teacher."""
    from mompo_teachers.train import main

    args = ["point_mass-line-x", "--algo", "sac", "--steps", "1200", "--eval-freq", "600", "--checkpoint-freq", "600",
            "--eval-episodes", "1", "--out", str(tmp_path / "zoo"), "--runs", str(tmp_path / "runs"),
            "--name", "line-x-sac", "--slim"]  # fmt: skip
    record = main(args)
    assert record["algo"] == "sac" and record["steps"] == 1200 and record["updates"] > 0
    assert len(record["evaluation"]["stddev_per_dim"]) == 2
    assert json.loads((tmp_path / "zoo" / "line-x-sac.json").read_text())["algo"] == "sac"
    assert (tmp_path / "runs" / "line-x-sac-s0" / "checkpoints").is_dir()
    teacher = Teacher.load(tmp_path / "zoo" / "line-x-sac.zip")
    assert teacher.kind == "sac"
    obs = th.zeros(3, 4)
    mean, std = teacher.distribution(obs)
    assert mean.shape == (3, 2) and bool((std > 0).all())


@pytest.mark.parametrize("extra", [["--preset", "small-budget"], ["--fast"], ["--train-freq", "1"], ["--v-max", "50"]])
def test_train_script_refuses_mompo_options_with_sac(tmp_path, extra, capsys):
    from mompo_teachers.train import main

    with pytest.raises(SystemExit):
        main(["point_mass-line-x", "--algo", "sac", "--runs", str(tmp_path), "--out", str(tmp_path), *extra])
    assert "these options are MOMPO's" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # refused before anything is written


def test_train_script_action_repeat_for_sac_counts_control_steps(tmp_path):
    """``--action-repeat 2`` (any algorithm): the env holds each action 2 control steps; ``--steps``
    counts control steps, and the record says which env options the teacher was trained with."""
    from mompo_teachers.train import main

    args = ["point_mass-line-x", "--algo", "sac", "--action-repeat", "2", "--steps", "2400", "--eval-freq", "1200",
            "--checkpoint-freq", "1200", "--eval-episodes", "1", "--out", str(tmp_path / "zoo"),
            "--runs", str(tmp_path / "runs"), "--name", "line-x-sac-ar2"]  # fmt: skip
    record = main(args)
    assert record["steps"] == 2400 and record["agent_steps"] == 1200
    assert record["env_kwargs"] == {"action_repeat": 2}
    assert 0 < record["updates"] <= 1200 - 1000 + 1  # SAC's learning_starts=1000 agent steps


@pytest.mark.parametrize("value", ["0", "-1"])
def test_train_script_refuses_a_bad_action_repeat(tmp_path, value, capsys):
    from mompo_teachers.train import main

    with pytest.raises(SystemExit):
        main(["point_mass-line-x", "--action-repeat", value, "--runs", str(tmp_path), "--out", str(tmp_path)])
    assert f"--action-repeat must be an integer >= 1 (control steps per action), got {value}" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_train_script_resume_without_a_buffer_refills_with_the_policy(tmp_path):
    """``--resume`` from a slim checkpoint (no replay buffer): the model continues from its own steps, refills
    5,000 agent steps before it updates again, and refills them with its policy, not with uniform actions."""
    from mompo_teachers.train import main

    common = ["point_mass-line-x", "--preset", "small-budget", "--eval-freq", "600", "--checkpoint-freq", "600",
              "--eval-episodes", "1", "--out", str(tmp_path / "zoo"), "--runs", str(tmp_path / "runs"), "--slim",
              "--run-name", "r", "--buffer", "none"]  # fmt: skip
    main([*common, "--steps", "1200"])
    checkpoints = tmp_path / "runs" / "r" / "checkpoints"
    assert not list(checkpoints.glob("*replay_buffer*"))
    record = main([*common, "--steps", "1800", "--resume"])
    assert record["steps"] == 1800
    resumed = MOMPO.load(tmp_path / "runs" / "r" / "final_model.zip")
    assert resumed.warmup_actions == "policy"
    assert resumed.learning_starts == 600 + 5000  # 1200 control steps = 600 agent steps (action repeat 2)
    chosen = MOMPO.load(tmp_path / "runs" / "r" / ("final_model.zip" if record["chosen"] == "final" else "best_model.zip"))
    assert record["chosen_agent_steps"] == chosen.num_timesteps and record["chosen_steps"] == 2 * chosen.num_timesteps
    assert record["chosen_updates"] == chosen._n_updates
    assert record["wall_clock_total_s"] > record["wall_clock_s"] > 0  # the first invocation's time is counted


def test_train_script_keeps_the_latest_buffer_and_resumes_with_it(tmp_path, capsys):
    """The default ``--buffer latest``: each checkpoint's replay buffer replaces the previous one (no partial
    file left); ``--resume`` continues that buffer instead of refilling it; a corrupt one is a clear error."""
    from stable_baselines3.common.save_util import load_from_pkl

    from mompo_teachers.train import main

    common = ["point_mass-line-x", "--preset", "small-budget", "--eval-freq", "600", "--checkpoint-freq", "600",
              "--eval-episodes", "1", "--out", str(tmp_path / "zoo"), "--runs", str(tmp_path / "runs"), "--slim",
              "--run-name", "r"]  # fmt: skip
    main([*common, "--steps", "1200"])
    checkpoints = tmp_path / "runs" / "r" / "checkpoints"
    assert sorted(p.name for p in checkpoints.glob("*.pkl")) == ["teacher_replay_buffer_600_steps.pkl"]
    # agent steps: SB3 checkpoints before it stores the step's transition
    assert load_from_pkl(checkpoints / "teacher_replay_buffer_600_steps.pkl").pos == 599
    main([*common, "--steps", "1800", "--resume"])
    assert sorted(p.name for p in checkpoints.glob("*.pkl")) == ["teacher_replay_buffer_900_steps.pkl"]
    # the loaded buffer continued (a refill would be at 299)
    assert load_from_pkl(checkpoints / "teacher_replay_buffer_900_steps.pkl").pos == 599 + 299
    resumed = MOMPO.load(tmp_path / "runs" / "r" / "final_model.zip")
    assert resumed.learning_starts == 5000 and resumed.warmup_actions == "uniform"  # the preset's: no refill

    (checkpoints / "teacher_replay_buffer_900_steps.pkl").write_bytes(b"not a pickle")
    with pytest.raises(SystemExit):
        main([*common, "--steps", "2400", "--resume"])
    err = capsys.readouterr().err
    assert "cannot read the replay buffer" in err and "teacher_replay_buffer_900_steps.pkl" in err


def test_train_script_resume_skips_a_truncated_checkpoint_and_keeps_it(tmp_path, capsys):
    """A run killed while SB3 wrote its newest checkpoint zip: ``--resume`` names that file and the error,
    does not delete it, and continues from the one before it with that one's replay buffer; a newest
    checkpoint without its buffer is named with the older one that has a buffer; none readable is an error."""
    from stable_baselines3.common.save_util import load_from_pkl

    from mompo_teachers.train import main

    common = ["point_mass-line-x", "--preset", "small-budget", "--eval-freq", "600", "--checkpoint-freq", "600",
              "--eval-episodes", "1", "--out", str(tmp_path / "zoo"), "--runs", str(tmp_path / "runs"), "--slim",
              "--run-name", "r", "--buffer", "all"]  # fmt: skip
    main([*common, "--steps", "1200"])
    checkpoints = tmp_path / "runs" / "r" / "checkpoints"
    assert sorted(p.name for p in checkpoints.glob("teacher_*_steps.zip")) == [
        "teacher_300_steps.zip",
        "teacher_600_steps.zip",
    ]
    newest = checkpoints / "teacher_600_steps.zip"
    newest.write_bytes(newest.read_bytes()[:1000])  # killed mid-write; its buffer was never written
    (checkpoints / "teacher_replay_buffer_600_steps.pkl").unlink()
    capsys.readouterr()
    record = main([*common, "--steps", "1800", "--resume"])
    out, err = capsys.readouterr()
    assert f"--resume: skipping the unreadable checkpoint {newest}" in err
    assert "resumed from" in out and "teacher_300_steps.zip at 300 steps" in out
    MOMPO.load(newest)  # not deleted: the resumed run wrote a whole checkpoint over it when it got to 600 again
    assert record["steps"] == 1800
    # the 300-step buffer (299 transitions) was continued, not refilled (a refill would be at 599)
    assert load_from_pkl(checkpoints / "teacher_replay_buffer_900_steps.pkl").pos == 299 + 599

    (checkpoints / "teacher_replay_buffer_900_steps.pkl").unlink()  # newest zip fine, its buffer gone
    main([*common, "--steps", "2000", "--resume"])
    err = capsys.readouterr().err
    assert "teacher_900_steps.zip has no replay buffer beside it, teacher_600_steps.zip has one" in err

    for zip_file in checkpoints.glob("teacher_*_steps.zip"):
        zip_file.write_bytes(b"not a zip")
    with pytest.raises(SystemExit):
        main([*common, "--steps", "2400", "--resume"])
    err = capsys.readouterr().err
    assert "--resume: no checkpoint in the run folder can be read" in err and "teacher_900_steps.zip" in err
    with pytest.raises(SystemExit):  # the same under --export-only, which names its own option
        main([*common, "--steps", "2400", "--export-only"])
    err = capsys.readouterr().err
    assert "--export-only: no checkpoint in the run folder can be read" in err
    assert "--resume: no checkpoint" not in err and "--resume: skipping" not in err
