"""The experiment layer: configs and their validation, aggregation, and a sweep through Ray Tune end to end."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import re

import numpy as np
import pytest

from mompo_sb3.experiments import (
    FIGURES,
    Budget,
    ConfigError,
    Figure,
    Setting,
    TeacherSpec,
    Trial,
    expand,
    get_figure,
    iqm,
    mean_ci,
    prepare,
    run_serial,
    validate,
)
from mompo_sb3.experiments.__main__ import main as cli_main
from mompo_sb3.experiments.analysis import aggregate_curves, analyse
from mompo_sb3.experiments.figures import POINT_MASS_AGENT
from mompo_sb3.runtime import FAST_OPTIONS

TINY_AGENT = {
    **POINT_MASS_AGENT,
    "learning_starts": 100,
    "batch_size": 32,
    "policy_kwargs": {"net_arch": {"pi": [16], "qf": [16]}},
    "n_action_samples": 4,
    **dict.fromkeys(FAST_OPTIONS, False),  # no compilation in the tests' tiny trials
}
TINY = Budget(steps=300, eval_every=150, eval_episodes=1, seeds=1)


@pytest.fixture
def tiny_figure(monkeypatch):
    """A registered two-setting figure: one trial that trains, one whose agent raises at construction."""
    figure = Figure(
        name="tiny",
        title="tiny",
        paper="test",
        settings=(
            Setting("ok", "mompo/point_mass-origin-v0", agent=TINY_AGENT),
            Setting(
                "broken",
                "mompo/point_mass-origin-v0",
                agent={**TINY_AGENT, "policy_kwargs": {**TINY_AGENT["policy_kwargs"], "n_atoms": 1}},
            ),
        ),
        scales={"small": TINY},
        measures=("final_distance",),
    )
    monkeypatch.setitem(FIGURES, "tiny", figure)
    return figure


def test_every_figure_expands_and_validates():
    """All the paper's figures (humanoid ones too) parse, expand and pass validation, teacher files included."""
    for figure in FIGURES.values():
        for scale in figure.scales:
            trials = expand(figure, scale)
            assert len({t.trial_id for t in trials}) == len(trials), figure.name
            # what a Ray trial receives (JSON) rebuilds the same trial
            assert all(Trial.from_dict(json.loads(json.dumps(t.to_dict()))) == t for t in trials), figure.name
        validate(expand(figure, "small", seeds=1))
    speedup = expand(get_figure("point_mass-teachers-speedup"), "small")
    assert {t.variant for t in speedup} == {
        "no teachers",
        "two line teachers",
        "two line teachers, epsilon_task 0.01",
        "SAC",
        "two line teachers, off-axis stddev x10",
    }
    assert len(speedup) == 50  # >= 10 seeds per setting
    stand = expand(get_figure("humanoid-stand-stand-teacher"), "small")
    # two sparsity panels: no teacher (3 seeds), the stand teacher at 3 bounds (3 seeds), the hybrid at 0.1 (1 seed)
    assert len(stand) == 2 * 3 + 2 * 3 * 3 + 2
    sparse = [t for t in stand if t.setting.env_kwargs.get("stand_margin") == 0.0]
    assert len(sparse) == len(stand) // 2
    assert all(t.setting.env_kwargs["upright_margin"] == 0.0 for t in sparse)
    hybrid = [t for t in stand if t.setting.preset != "humanoid-teachers"]
    assert len(hybrid) == 2 and all(t.seed == 0 and t.setting.teacher_epsilon == 0.1 for t in hybrid)
    assert all("teacher_epsilon" not in t.grid_values for t in hybrid)
    # --setting: a subset of the figure's settings, the same trials as in the whole figure
    only = expand(get_figure("point_mass-teachers-speedup"), "small", settings=["SAC", "no teachers"])
    assert {t.variant for t in only} == {"SAC", "no teachers"} and len(only) == 20
    assert {t.trial_id for t in only} <= {t.trial_id for t in speedup}


def test_config_errors_before_anything_is_written(tmp_path):
    with pytest.raises(ConfigError, match="unknown figure 'nope'.*known figures"):
        prepare("nope", out=tmp_path)
    with pytest.raises(ConfigError, match="no grid key 'env.walk_margin'.*its grid keys"):
        prepare("point_mass-negative-bound", grid={"env.walk_margin": [0.0]}, out=tmp_path)
    with pytest.raises(ConfigError, match="has no setting 'SACC'; its settings: \\['no teachers'"):
        prepare("point_mass-teachers-speedup", settings=["SACC"], out=tmp_path)
    with pytest.raises(ConfigError, match="no scale 'huge'"):
        prepare("point_mass-composition", scale="huge", out=tmp_path)
    with pytest.raises(ConfigError, match="budget steps must be an integer >= 1, got 0"):
        prepare("point_mass-composition", budget={"steps": 0}, out=tmp_path)
    figure = get_figure("point_mass-composition")
    bad_key = dataclasses.replace(figure, grid={"sparsity": [0.0]})
    with pytest.raises(
        ConfigError, match="unknown grid key 'sparsity'; allowed: epsilon_task, teacher_epsilon, env, env.NAME"
    ):
        expand(bad_key, "small")
    with pytest.raises(ConfigError, match="grid key 'env': each value must map env keywords to values, got 0.35"):
        expand(dataclasses.replace(figure, grid={"env": [0.35]}), "small")
    setting = figure.settings[0]
    cases = {
        "has no keyword\\(s\\) \\['margin'\\]": dataclasses.replace(setting, env_kwargs={"margin": 0.1}),
        "MOMPO has no keyword\\(s\\) \\['learning_rat'\\]": dataclasses.replace(setting, agent={"learning_rat": 1e-3}),
        "unknown env id 'mompo/nope-v0'": dataclasses.replace(setting, env_id="mompo/nope-v0"),
        "teacher 'missing'.*neither a file nor a shipped teacher": dataclasses.replace(
            setting, teachers=(TeacherSpec("missing", "/no/such/teacher.zip"),), teacher_epsilon=0.1
        ),
        # a point_mass teacher on the humanoid: its spaces do not match the env's
        "teacher 'line_x'.*observation": dataclasses.replace(
            setting,
            env_id="mompo/humanoid-stand-v0",
            teachers=(TeacherSpec("line_x", "point_mass-line-x"),),
            teacher_epsilon=0.1,
        ),
        "2 teacher bounds for 1 teachers": dataclasses.replace(
            setting, teachers=(TeacherSpec("line_x", "point_mass-line-x"),), teacher_epsilon=(0.1, 0.2)
        ),
        "unknown teacher factory 'nope'": dataclasses.replace(
            setting, teachers=(TeacherSpec("f", "factory:nope"),), teacher_epsilon=0.1
        ),
    }
    for message, bad in cases.items():
        with pytest.raises(ConfigError, match=message):
            validate(expand(dataclasses.replace(figure, settings=(bad,), grid={}), "small", seeds=1))
    assert not any(tmp_path.iterdir())  # nothing written
    assert cli_main(["run", "nope", "--out", str(tmp_path)]) == 2
    assert cli_main(["plot", "point_mass-composition", "--out", str(tmp_path)]) == 2  # nothing run yet
    assert cli_main(["run", "point_mass-composition", "--grid", "epsilon_task", "--out", str(tmp_path)]) == 2


def test_mean_ci_and_iqm_against_hand_computed_values():
    x = [1.0, 2.0, 3.0, 4.0, 5.0]
    mean, low, high = mean_ci(x)
    assert mean == 3.0
    # normal approximation by hand: 3 +- 1.96 * sqrt(2) / sqrt(5) = [1.76, 4.24]; the percentile bootstrap is close
    assert 1.5 < low < 2.1 and 3.9 < high < 4.5
    assert mean_ci([7.0, 7.0, 7.0]) == (7.0, 7.0, 7.0)
    single = mean_ci([2.0])
    assert single[0] == 2.0 and math.isnan(single[1]) and math.isnan(single[2])
    # IQM (trim 25% each side of 10 values: the mean of the 3rd..8th) ignores the outlier
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8, 9, 1000]) == pytest.approx(5.5)
    assert math.isnan(iqm([1, 2, 3]))  # fewer than 10 seeds
    curves = {
        "a": {
            s: [
                {"control_steps": 0, "wall_s": 0, "return_mean": 0.0},
                {"control_steps": 10, "wall_s": 2 * s, "return_mean": v},
            ]
            for s, v in enumerate([1.0, 2.0, 3.0, 4.0, 5.0])
        },  # fmt: skip
    }
    rows = aggregate_curves(curves, ["return_mean"])
    last = [r for r in rows if r["control_steps"] == 10][0]
    assert (last["n_seeds"], last["mean"], last["wall_s_mean"]) == (5, 3.0, 4.0)
    assert (last["ci_low"], last["ci_high"]) == pytest.approx((low, high))


def test_serial_sweep_records_a_failed_trial_and_goes_on(tmp_path, tiny_figure):
    trials, root = prepare("tiny", out=tmp_path)
    status = run_serial(trials, root)
    assert status == {"ok__s0": "done", "broken__s0": "failed"}
    failed = json.loads((root / "trials" / "broken__s0" / "result.json").read_text())
    assert failed["status"] == "failed" and "n_atoms" in failed["error"]
    result = analyse(root)
    by_id = {r["trial_id"]: r for r in result["trials"]}
    assert by_id["broken__s0"]["status"] == "failed" and "n_atoms" in by_id["broken__s0"]["error"]
    assert {r["variant"] for r in result["rows"]} == {"ok"}  # the failed trial is not aggregated
    rows = list(csv.DictReader((root / "trials" / "ok__s0" / "eval.csv").read_text().splitlines()))
    assert [int(r["control_steps"]) for r in rows] == [0, 150, 300]
    finals = [float(v) for k, v in rows[-1].items() if re.fullmatch(r"final_distance_\d+", k)]
    assert len(finals) == TINY.eval_episodes and float(rows[-1]["final_distance_median"]) == pytest.approx(np.median(finals))
    assert all(0.0 < d < 0.3 * math.sqrt(2) for d in finals)  # inside the arena, not at the target by chance
    assert (root / "trajectories_ok.png").is_file() and (root / "return_mean.png").is_file()


def test_cli_runs_one_setting_and_the_folder_still_describes_the_figure(tmp_path, tiny_figure, capsys):
    """``run --setting ok``: only that setting's trial runs; sweep.json and trials.csv list every trial."""
    assert cli_main(["run", "tiny", "--setting", "ok", "--no-ray", "--out", str(tmp_path)]) == 0
    assert "1 of 2 trials" in capsys.readouterr().out
    root = tmp_path / "tiny" / "small"
    assert (root / "trials" / "ok__s0" / "result.json").is_file()
    assert not (root / "trials" / "broken__s0").exists()  # not run, so not failed either
    from mompo_sb3.experiments.sweep import load_sweep

    assert {t.trial_id for t in load_sweep(root)} == {"ok__s0", "broken__s0"}
    status = {r["trial_id"]: r["status"] for r in csv.DictReader((root / "trials.csv").read_text().splitlines())}
    assert status == {"ok__s0": "done", "broken__s0": "not run"}
    assert cli_main(["run", "tiny", "--setting", "okk", "--no-ray", "--out", str(tmp_path)]) == 2
    assert "has no setting 'okk'" in capsys.readouterr().err
    # --only-seed: that seed's trials only, into the same folder (as a second process beside the first would)
    assert cli_main(["run", "tiny", "--setting", "ok", "--seeds", "2", "--only-seed", "1", "--no-ray",
                     "--out", str(tmp_path)]) == 0  # fmt: skip
    assert "1 of 4 trials" in capsys.readouterr().out
    assert (root / "trials" / "ok__s1" / "result.json").is_file() and not (root / "trials" / "broken__s1").exists()
    assert cli_main(["run", "tiny", "--seeds", "2", "--only-seed", "2", "--no-ray", "--out", str(tmp_path)]) == 2
    assert "--only-seed 2: the sweep's seeds are [0, 1]" in capsys.readouterr().err
    assert not (root / "trials" / "ok__s2").exists()


def test_ray_tune_sweep_end_to_end_and_resume(tmp_path, monkeypatch):
    """Two point_mass trials through Ray Tune; a rerun skips them; a grown grid runs only the new trial."""
    pytest.importorskip("ray.tune")
    import ray

    figure = dataclasses.replace(get_figure("point_mass-composition"), name="tiny-ray",
                                 settings=(dataclasses.replace(get_figure("point_mass-composition").settings[0], agent=TINY_AGENT),),
                                 scales={"small": dataclasses.replace(TINY, seeds=2)})  # fmt: skip
    monkeypatch.setitem(FIGURES, "tiny-ray", figure)
    try:
        assert cli_main(["run", "tiny-ray", "--cpus", "2", "--out", str(tmp_path)]) == 0
        root = tmp_path / "tiny-ray" / "small"
        stamps = {p.parent.name: p.stat().st_mtime_ns for p in (root / "trials").glob("*/eval.csv")}
        assert set(stamps) == {"composed__s0", "composed__s1"}
        aggregate = list(csv.DictReader((root / "aggregate.csv").read_text().splitlines()))
        finals = [r for r in aggregate if r["metric"] == "final_distance_median" and r["control_steps"] == "300"]
        assert len(finals) == 1 and finals[0]["n_seeds"] == "2"
        assert (root / "final_distance_median.png").is_file() and (root / "trajectories_composed.png").is_file()
        # the same grid again: Tune's restore, nothing rerun
        assert cli_main(["run", "tiny-ray", "--cpus", "2", "--out", str(tmp_path)]) == 0
        # a grown grid: a new Tune experiment, the finished trials return from their result.json
        assert cli_main(["run", "tiny-ray", "--seeds", "3", "--cpus", "2", "--out", str(tmp_path)]) == 0
        after = {p.parent.name: p.stat().st_mtime_ns for p in (root / "trials").glob("*/eval.csv")}
        assert {k: after[k] for k in stamps} == stamps
        assert "composed__s2" in after
        assert (root / "tune-2").is_dir()
    finally:
        ray.shutdown()


def test_trial_measures_on_known_policies(tmp_path):
    """teacher_kl is 0 for the teacher itself and the learned-epsilon factory teacher drives into the wall."""
    from mompo_sb3 import MOMPO, Teacher
    from mompo_sb3.experiments.teachers import teacher_path
    from mompo_sb3.experiments.trial import _diag_gaussian_kl

    mu, std = np.array([[0.1, -0.2]]), np.array([[0.5, 0.3]])
    assert _diag_gaussian_kl(mu, std, mu, std) == pytest.approx([0.0])
    # KL(N(0,1) || N(1,1)) = 0.5 per dimension
    assert _diag_gaussian_kl(np.zeros((1, 2)), np.ones((1, 2)), np.ones((1, 2)), np.ones((1, 2))) == pytest.approx([1.0])
    path = teacher_path("factory:point_mass-push-right", tmp_path)
    assert path.is_file() and teacher_path("factory:point_mass-push-right", tmp_path) == path  # built once
    teacher = Teacher.load(path)
    import torch as th

    mean, _ = teacher.distribution(th.zeros(3, 4))
    assert th.allclose(mean, th.tensor([0.8, 0.0]).expand(3, 2))
    assert MOMPO.load(path).policy is not None


def test_humanoid_figures_build_their_agents_on_mompos_own_step(tmp_path):
    """Each humanoid figure's MOMPO trials build their agent (preset, shipped teachers, learned bounds within
    log N) on ``humanoid-teachers`` (the task in the E-step's fit, trust regions against the target policy), with the
    same update in the settings with and without teachers; the stand figure's hybrid row is labelled as such."""
    from mompo_sb3.experiments.figures import HUMANOID_AGENT, HUMANOID_PRESET, HUMANOID_TEACHER_AGENT, HYBRID_PRESET
    from mompo_sb3.experiments.trial import build_agent, make_env

    names = ("humanoid-stand-stand-teacher", "humanoid-walk-stand-teacher", "humanoid-walk-switching",
             "humanoid-walk-learned-epsilon")  # fmt: skip
    labels = set()
    for name in names:
        for trial in {t.variant: t for t in expand(get_figure(name), "small", seeds=1)}.values():
            setting = trial.setting
            hybrid = setting.preset == HYBRID_PRESET
            if hybrid:
                assert setting.label.startswith("hybrid (SAC task step)") and name == "humanoid-stand-stand-teacher"
            else:
                expected = {**HUMANOID_AGENT, **(HUMANOID_TEACHER_AGENT if setting.teachers else {})}
                assert setting.preset == HUMANOID_PRESET and dict(setting.agent) == expected, trial.variant
            setting = dataclasses.replace(setting, agent={**setting.agent, "buffer_size": 1000})
            env = make_env(setting)
            model = build_agent(setting, 0, env, tmp_path)
            assert model.n_action_samples == 8 and model.policy.n_critics == 2, trial.variant
            assert (type(model).__name__ == "SACWithTeachers") is hybrid
            assert hybrid or (model.trust_region_policy, model.reparam_weight) == ("target", 1.0)
            forms = {o.form for o in model.objectives if o.name in {spec.name for spec in setting.teachers}}
            assert hybrid or not setting.teachers or forms == {"log_ratio"}, (trial.variant, forms)
            teacher_names = [o.name for o in model.objectives if o.name in {spec.name for spec in setting.teachers}]
            assert len(teacher_names) == len(setting.teachers), (trial.variant, [o.name for o in model.objectives])
            env.close()
            labels.add((name, setting.label))
    assert len(labels) == 10  # 3 + 2 + 2 + 3 settings, each over its grid (bounds, sparsity)


def test_a_killed_trial_resumes_from_its_checkpoint(tmp_path, monkeypatch):
    """checkpoint_every: a trial that fails after its checkpoint resumes from it when run again (its earlier rows
    kept, not redone; its training log continued), with a teacher; a bad or foreign checkpoint is an error naming
    the file, and nothing is deleted; a finished trial leaves no checkpoint."""
    from mompo_sb3.experiments import trial as trial_module
    from mompo_sb3.experiments.trial import CheckpointError, run_trial

    agent = {**TINY_AGENT, "buffer_size": 1000}
    setting = Setting("taught", "mompo/point_mass-line-x-v0", agent=agent, teachers=(TeacherSpec("y", "point_mass-line-y"),))
    budget = Budget(steps=300, eval_every=100, eval_episodes=1, seeds=1, checkpoint_every=150)
    trial = Trial("tiny-ckpt", "small", setting, "taught", {}, 0, budget, ())
    folder = tmp_path / trial.trial_id
    real_evaluate, calls = trial_module.evaluate, []

    def evaluate_then_die(*args, **kwargs):
        calls.append(1)
        if len(calls) == 4:  # the evaluation at 300 steps, after the checkpoint at 150
            raise RuntimeError("killed")
        return real_evaluate(*args, **kwargs)

    monkeypatch.setattr(trial_module, "evaluate", evaluate_then_die)
    with pytest.raises(RuntimeError, match="killed"):
        run_trial(trial, folder)
    assert json.loads((folder / "result.json").read_text())["status"] == "failed"
    pointer = json.loads((folder / "checkpoint.json").read_text())
    assert pointer["control_steps"] >= 150 and (folder / pointer["folder"] / "replay_buffer.pkl").is_file()
    assert [p.name for p in folder.glob("checkpoint-*")] == [pointer["folder"]]  # only the newest kept
    before = list(csv.DictReader((folder / "eval.csv").read_text().splitlines()))
    assert [int(r["control_steps"]) for r in before] == [0, 100, 200]
    logged = len(list(csv.DictReader((folder / "progress.csv").read_text().splitlines())))
    monkeypatch.setattr(trial_module, "evaluate", real_evaluate)

    # a checkpoint of another trial (another seed), one past the budget, a corrupt pointer: errors, nothing deleted
    other = dataclasses.replace(trial, seed=1)
    with pytest.raises(CheckpointError, match=r"of another trial \(differs in \['seed'\]\).*move .*checkpoint.json"):
        run_trial(other, folder)
    short = dataclasses.replace(trial, budget=dataclasses.replace(budget, steps=100))
    with pytest.raises(CheckpointError, match=r"at 1[5-9]\d control steps, past the trial's budget of 100"):
        run_trial(short, folder)
    saved = (folder / "checkpoint.json").read_text()
    (folder / "checkpoint.json").write_text("{not json")
    with pytest.raises(CheckpointError, match=r"cannot read its checkpoint .*checkpoint.json.*start the trial over"):
        run_trial(trial, folder)
    assert (folder / pointer["folder"] / "model.zip").is_file()
    (folder / "checkpoint.json").write_text(saved)

    result = run_trial(trial, folder)
    assert result["status"] == "done" and result["final"]["control_steps"] == 300
    after = list(csv.DictReader((folder / "eval.csv").read_text().splitlines()))
    assert [int(r["control_steps"]) for r in after] == [0, 100, 200, 300]
    # the rows up to the checkpoint are the first segment's own (same wall clock), the 200 row is redone
    assert [r["wall_s"] for r in after[:2]] == [r["wall_s"] for r in before[:2]]
    assert float(after[-1]["wall_s"]) >= float(before[-1]["wall_s"])
    # the training log: the first segment's rows up to the checkpoint, then the resumed run's (one per evaluation
    # here: SB3's own dumps come every 4 episodes), with the teacher's temperature
    log = list(csv.DictReader((folder / "progress.csv").read_text().splitlines()))
    assert logged == 3 and [int(r["time/total_timesteps"]) for r in log] == [0, 100, 200, 300]
    assert float(log[-1]["train/y/temperature"]) > 0 and float(log[-1]["eval/return_mean"]) == float(after[-1]["return_mean"])
    assert not (folder / "checkpoint.json").exists() and not list(folder.glob("checkpoint-*"))
    assert (folder / "model.zip").is_file()


def test_checkpoint_every_in_the_budget_and_on_the_command_line(tmp_path):
    assert all(
        t.budget.checkpoint_every == t.budget.eval_every for t in expand(get_figure("humanoid-stand-stand-teacher"), "small")
    )
    assert expand(get_figure("point_mass-composition"), "small")[0].budget.checkpoint_every == 0
    trials = expand(get_figure("humanoid-stand-stand-teacher"), "small", budget={"checkpoint_every": 0})
    assert trials[0].budget.checkpoint_every == 0
    with pytest.raises(ConfigError, match="budget checkpoint_every must be an integer >= 0, got -1"):
        prepare("point_mass-composition", budget={"checkpoint_every": -1}, out=tmp_path)
    assert cli_main(["run", "point_mass-composition", "--checkpoint-every", "-5", "--out", str(tmp_path)]) == 2
    # an old sweep.json (no checkpoint_every) still loads
    data = dataclasses.asdict(expand(get_figure("point_mass-composition"), "small")[0])
    del data["budget"]["checkpoint_every"]
    assert Trial.from_dict(data).budget.checkpoint_every == 0


_KILL_AFTER_CHECKPOINT = """
import json, os, signal, sys
from pathlib import Path
from mompo_sb3.experiments import Trial
from mompo_sb3.experiments import trial as trial_module

real_write = trial_module.write_checkpoint

def write_then_die(model, trial_dir, state):
    folder = real_write(model, trial_dir, state)
    if state["agent_steps"] >= int(sys.argv[3]):
        os.kill(os.getpid(), signal.SIGKILL)  # no clean-up, no result.json: as a killed machine leaves it
    return folder

trial_module.write_checkpoint = write_then_die
trial_module.run_trial(Trial.from_dict(json.loads(sys.argv[1])), Path(sys.argv[2]))
"""


def test_a_figure_trial_killed_after_a_checkpoint_ends_where_the_uninterrupted_one_ends(tmp_path):
    """point_mass-composition's own setting (teachers, policy_kwargs, train_freq 1; fp32 and eager here), its
    process SIGKILLed right after a checkpoint mid-training and run again: the same checkpoint is accepted (the
    trial record is the trial's), and the resumed trial makes the same updates and the same evaluations, to the
    last digit, as the same trial run without a break."""
    import signal
    import subprocess
    import sys

    from mompo_sb3.experiments.trial import run_trial

    figure = get_figure("point_mass-composition")
    (trial,) = [t for t in expand(figure, "small", seeds=1) if t.variant == "composed"]
    agent = {**trial.setting.agent, **dict.fromkeys(FAST_OPTIONS, False), "learning_starts": 300, "batch_size": 64}
    budget = Budget(steps=700, eval_every=100, eval_episodes=2, seeds=1, checkpoint_every=100)
    trial = dataclasses.replace(trial, setting=dataclasses.replace(trial.setting, agent=agent), budget=budget)

    whole = run_trial(trial, tmp_path / "whole")
    broken = tmp_path / "broken"
    proc = subprocess.run([sys.executable, "-c", _KILL_AFTER_CHECKPOINT, json.dumps(trial.to_dict(), default=str),
                           str(broken), "500"], capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert json.loads((broken / "checkpoint.json").read_text())["agent_steps"] == 500
    assert not (broken / "result.json").exists()
    resumed = run_trial(trial, broken)

    def rows(folder):
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader((folder / "eval.csv").open())]

    assert [int(r["control_steps"]) for r in rows(broken)] == list(range(0, 701, 100))
    assert rows(broken) == rows(tmp_path / "whole")
    # SB3 trains after the steps past learning_starts; the evaluation at 700 comes before that step's update
    assert int(resumed["final"]["updates"]) == int(whole["final"]["updates"]) == 700 - 300 - 1
    assert float(rows(broken)[-1]["return_mean"]) != float(rows(broken)[3]["return_mean"])  # it did learn between


def test_mompo_leaves_the_callers_policy_kwargs_unchanged():
    from mompo_sb3 import MOMPO

    policy_kwargs = {"net_arch": {"pi": [16], "qf": [16]}, "n_atoms": 11}
    model = MOMPO("MlpPolicy", "mompo/point_mass-origin-v0", policy_kwargs=policy_kwargs, learning_starts=10)
    assert policy_kwargs == {"net_arch": {"pi": [16], "qf": [16]}, "n_atoms": 11}
    assert model.policy_kwargs["n_objectives"] == 2 and model.n_atoms == 11  # the model's own copy has its keys


def test_a_trial_another_figure_already_ran_is_reused_not_trained_again(tmp_path, monkeypatch):
    """The walk figures share their no-teacher settings: a trial with the same env, agent, teachers, seed and budget
    as a finished trial of another figure (under the same output folder) is copied, not trained; one that differs in
    any of those is trained."""
    from mompo_sb3.experiments import trial as trial_module

    agent = {**TINY_AGENT, "learning_starts": 50}
    first = Figure("first", "t", "test", (Setting("no teacher", "mompo/point_mass-origin-v0", agent=agent),),
                   {"small": TINY})  # fmt: skip
    second = Figure(
        "second", "t", "test",
        (
            Setting("no teachers", "mompo/point_mass-origin-v0", agent=agent),  # the same trial, another label
            Setting("other bound", "mompo/point_mass-origin-v0", agent=agent, epsilon_task=0.05),
        ),
        {"small": Budget(steps=300, eval_every=150, eval_episodes=1, seeds=1, checkpoint_every=150)},
    )  # fmt: skip
    assert run_serial(expand(first, "small"), tmp_path / "first" / "small") == {"no_teacher__s0": "done"}
    trained = []
    real_train = trial_module._train
    monkeypatch.setattr(trial_module, "_train", lambda trial, *a: trained.append(trial.trial_id) or real_train(trial, *a))
    status = run_serial(expand(second, "small"), tmp_path / "second" / "small")
    assert status == {"no_teachers__s0": "done", "other_bound__s0": "done"}
    assert trained == ["other_bound__s0"]  # the identical one was not trained again
    done, copy = tmp_path / "first/small/trials/no_teacher__s0", tmp_path / "second/small/trials/no_teachers__s0"
    assert (copy / "eval.csv").read_text() == (done / "eval.csv").read_text()
    assert json.loads((copy / "reused.json").read_text())["from"] == str(done)
    result = json.loads((copy / "result.json").read_text())
    assert result["status"] == "done" and result["trial_id"] == "no_teachers__s0"
    # the second figure's aggregates count the reused trial
    rows = analyse(tmp_path / "second" / "small")["rows"]
    assert {row["variant"] for row in rows} == {"no teachers", "other bound"}
    # another seed is another trial: trained
    trained.clear()
    run_serial(expand(dataclasses.replace(first, name="third"), "small", seeds=2)[1:], tmp_path / "third" / "small")
    assert trained == ["no_teacher__s1"]


def test_the_walk_figures_share_their_no_teacher_trials():
    """humanoid-walk-stand-teacher and humanoid-walk-switching have the same no-teacher trials (panels walk_margin 1.0
    and 0.0, 500k control steps at the small scale): one run serves both."""
    from mompo_sb3.experiments.trial import identity

    def no_teacher(name):
        trials = expand(get_figure(name), "small", settings=["no teacher"])
        return {json.dumps(identity(t), sort_keys=True): t.trial_id for t in trials}

    stand, switching = no_teacher("humanoid-walk-stand-teacher"), no_teacher("humanoid-walk-switching")
    assert len(stand) == 2 * 3 and stand.keys() == switching.keys()  # 2 panels x 3 seeds
    assert all(t.budget.steps == 500_000 for t in expand(get_figure("humanoid-walk-learned-epsilon"), "small"))
    with_teacher = expand(get_figure("humanoid-walk-stand-teacher"), "small", settings=["stand teacher"])
    assert not {json.dumps(identity(t), sort_keys=True) for t in with_teacher} & stand.keys()


def test_humanoid_teacher_settings_use_the_papers_kl_form_and_no_teacher_ones_nothing_extra():
    from mompo_sb3 import PRESETS

    assert PRESETS["humanoid-teachers"].kwargs["teacher_objective"] == "log_ratio"
    for name in ("humanoid-stand-stand-teacher", "humanoid-walk-switching", "humanoid-walk-learned-epsilon"):
        for setting in get_figure(name).settings:
            if setting.preset != "humanoid-teachers":
                continue  # the hybrid reference row
            assert dict(setting.agent) == ({"teacher_objective": "log_ratio"} if setting.teachers else {}), setting.label


def test_a_finished_trial_of_another_configuration_under_the_same_name_is_refused(tmp_path):
    """A figure's setting changed under the same label (here its task bound) finds its old finished folder: an error
    naming what differs, not the old results passed off as the new trial's."""
    from mompo_sb3.experiments.trial import CheckpointError, run_trial

    setting = Setting("ok", "mompo/point_mass-origin-v0", agent={**TINY_AGENT, "learning_starts": 50})
    figure = Figure("f", "t", "test", (setting,), {"small": TINY})
    (trial,) = expand(figure, "small")
    folder = tmp_path / "f" / "small" / "trials" / trial.trial_id
    done = run_trial(trial, folder)
    assert run_trial(trial, folder) == done  # the same trial: skipped
    changed = dataclasses.replace(trial, setting=dataclasses.replace(setting, epsilon_task=0.05))
    with pytest.raises(CheckpointError, match=r"holds a finished trial of another configuration \(differs in \['setting'\]; "
                       r"\{'setting': \['epsilon_task'\]\}\)"):  # fmt: skip
        run_trial(changed, folder)
    longer = dataclasses.replace(trial, budget=dataclasses.replace(TINY, steps=450))
    with pytest.raises(CheckpointError, match=r"differs in \['budget'\]"):
        run_trial(longer, folder)
