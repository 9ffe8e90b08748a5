"""The examples run with tiny budgets, so they never rot; and the shipped teachers are usable."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import mompo_envs  # noqa: F401  (registers the ids)
import mompo_teachers
from mompo_sb3 import MOMPO

ROOT = Path(__file__).resolve().parents[1]


def run_example(*args: str, timeout: int = 600) -> str:
    result = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-4000:]
    return result.stdout


def test_plot_curves_table_of_targets(tmp_path):
    """``--table`` reads the targets off the evaluations: the last one inside the wall-clock budget, the first at or
    over the threshold, the one at the step budget, the best; a run that stopped early or never reached the
    threshold says so, and no figure is written."""
    header = "control_steps,agent_steps,updates,wall_s,return_mean,return_std\n"
    rows = {
        "fast": ["500000,0,0,3600,599.99,1", "600000,0,0,7000,640.05,1", "700000,0,0,7300,700,1",
                 "1000000,0,0,9000,650,1"],
        "slow": ["500000,0,0,5000,100,1", "650000,0,0,7500,427.53,1"],
    }  # fmt: skip
    for name, lines in rows.items():
        (tmp_path / f"{name}.csv").write_text(header + "\n".join(lines) + "\n")
    out = run_example("examples/plot_curves.py", "--table", "--runs", str(tmp_path / "fast.csv"),
                      str(tmp_path / "slow.csv"), "--labels", "A", "B", "--out", str(tmp_path / "x.png"))  # fmt: skip
    lines = out.strip().splitlines()
    assert lines[0] == "| run | at the 2-hour mark | first >= 600 | at 1M control steps | best |"
    assert lines[2] == (
        "| A | 640.1 at 600k (1.94 h) | 640.1 at 600k (1.94 h) | 650.0 at 1000k (2.50 h) | 700.0 at 700k (2.03 h) |"
    )
    assert lines[3] == (
        "| B | 100.0 at 500k (1.39 h) | **not reached** (run to 650k) | not run (stopped at 650k) | 427.5 at 650k (2.08 h) |"
    )
    assert not (tmp_path / "x.png").exists()


@pytest.mark.docs
def test_docs_seed_table_is_the_csvs():
    """docs/humanoid.md's "Every seed at a glance" is what seed_table.sh reads off the committed eval CSVs today: a
    run added to the script, or a CSV re-exported, without the page regenerated fails here."""
    import os

    result = subprocess.run(["bash", "docs/results/humanoid-stand/scripts/seed_table.sh"], cwd=ROOT, text=True,
                            capture_output=True, env={**os.environ, "PYTHON": sys.executable}, timeout=120)  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    table = result.stdout.strip()
    assert table.count("\n") >= 3 and table in (ROOT / "docs/humanoid.md").read_text()


def test_plot_curves_legend_inside_or_below(tmp_path):
    """Both panels from eval.csv files (a run folder, or the CSV itself as committed under docs/results);
    ``--legend below`` puts every label (the published points too) under the panels, in a taller figure than the
    legend inside the steps panel; a path with no evaluations is an error naming it."""
    import matplotlib.image

    header = "control_steps,agent_steps,updates,wall_s,return_mean,return_std\n"
    for name, rows in {"a": ["0,0,0,0,5,1", "50000,25000,20000,900,40,9"], "b": ["0,0,0,0,6,1"]}.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "eval.csv").write_text(header + "\n".join(rows) + "\n")
    heights = {}
    for legend in ("steps", "below"):
        out = tmp_path / f"{legend}.png"
        run_example("examples/plot_curves.py", "--runs", str(tmp_path / "a"), str(tmp_path / "b" / "eval.csv"),
                    "--labels", "A", "B", "--published", "humanoid-stand", "--legend", legend, "--out", str(out))  # fmt: skip
        heights[legend] = matplotlib.image.imread(out).shape[0]
    assert heights["below"] > heights["steps"]
    missing = subprocess.run([sys.executable, "examples/plot_curves.py", "--runs", str(tmp_path / "c"), "--out",
                              str(tmp_path / "c.png")], cwd=ROOT, capture_output=True, text=True)  # fmt: skip
    assert missing.returncode != 0 and f"no evaluations at {tmp_path / 'c'}" in missing.stderr


def test_showcase(tmp_path):
    out = run_example("examples/showcase.py", "--out", str(tmp_path), "--frames", "2", "--gif-steps", "0",
                      "--width", "64", "--height", "48")  # fmt: skip
    assert len(list(tmp_path.glob("*.png"))) == 6 and "humanoid-stand-v0" in out


def test_compose_point_mass_tiny(tmp_path):
    out = run_example("examples/compose_point_mass.py", "--steps", "1100", "--seeds", "1", "--starts", "2",
                      "--no-fast", "--out", str(tmp_path))  # fmt: skip
    assert (tmp_path / "trajectories.png").exists() and (tmp_path / "results.csv").exists()
    import imageio.v2 as imageio

    frames = imageio.mimread(tmp_path / "composed.mp4", memtest=False)
    assert len(frames) == 500 and frames[0].shape == (240, 320, 3)  # 1000 control steps at 25 frames/s
    last = out.strip().splitlines()[-1]
    assert last.startswith("composed policy: median final distance to the origin ") and "over 2 episodes" in last
    assert "the paper's picture" in last  # either way: it says whether it is


def test_compose_point_mass_refuses_a_teacher_of_another_task_or_space(tmp_path):
    """Checked before any training: a line-y teacher given as the x = 0 teacher (its card says so), the humanoid's
    stand teacher (other spaces), a file that does not exist."""
    script = ROOT / "examples" / "compose_point_mass.py"
    cases = {
        mompo_teachers.path("point_mass-line-y"): "trained on mompo/point_mass-line-y-v0; --teacher-x takes a teacher "
        "of mompo/point_mass-line-x-v0",
        mompo_teachers.path("humanoid-stand"): "observation space has shape (67,), the learner's env (4,)",
        tmp_path / "missing.zip": "does not exist",
    }
    for path, message in cases.items():
        result = subprocess.run([sys.executable, str(script), "--teacher-x", str(path), "--out", str(tmp_path)],
                                cwd=ROOT, capture_output=True, text=True, timeout=120)  # fmt: skip
        assert result.returncode == 2, result.stderr
        assert message in result.stderr and str(path) in result.stderr, result.stderr
        assert "training" not in result.stdout


def test_learned_epsilon_tiny(tmp_path):
    run_example("examples/learned_epsilon_point_mass.py", "--steps", "1100", "--seeds", "1", "--record-every", "500",
                "--out", str(tmp_path))  # fmt: skip
    assert (tmp_path / "summary.md").exists() and (tmp_path / "epsilons.csv").read_text().count("\n") >= 3


def test_render_policies_side_by_side(tmp_path):
    """Two teachers and a saved MOMPO model, one clip: frames three panels wide, a PNG strip of three rows per frame."""
    import imageio.v2 as imageio

    model = MOMPO("MlpPolicy", "mompo/point_mass-origin-v0", policy_kwargs=dict(net_arch=dict(pi=[8], qf=[8])))
    model.save(tmp_path / "composed")
    out = run_example("examples/render_policy.py", "--env", "mompo/point_mass-origin-v0", "--teacher", "point_mass-line-x",
                      "point_mass-line-y", "--path", str(tmp_path / "composed.zip"), "--name", "clip", "--seconds", "0.5",
                      "--frames", "2", "--width", "64", "--height", "48", "--out", str(tmp_path))  # fmt: skip
    assert "'point_mass-line-x'" in out and "'composed'" in out
    frames = imageio.mimread(tmp_path / "clip.mp4")
    assert frames[0].shape[:2] == (48, 3 * 64) and len(frames) >= 10
    assert imageio.imread(tmp_path / "clip.png").shape[:2] == (2 * 48, 3 * 64)


def test_render_holds_each_decision_for_the_action_repeat(monkeypatch, tmp_path):
    """The policy decides every K control steps (its training's repeat); each control step is rendered."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("render_policy", Path(__file__).parents[1] / "examples/render_policy.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "render_policy", module)  # dataclasses look their module up
    spec.loader.exec_module(module)
    calls = []
    teacher = mompo_teachers.load("point_mass-line-x")
    original = teacher.deterministic_action
    monkeypatch.setattr(teacher, "deterministic_action", lambda obs: calls.append(1) or original(obs))
    args = module.Args(seconds=0.5, width=32, height=24, action_repeat=3)
    frames, _ = module.render(teacher, "mompo/point_mass-origin-v0", args)
    steps = len(frames) - 1
    assert steps >= 10 and len(calls) == -(-steps // 3)
    with pytest.raises(ValueError, match=r"--action-repeat must be an integer >= 1 .*got -1"):
        module.main(["--teacher", "point_mass-line-x", "--action-repeat", "-1", "--out", str(tmp_path)])


def test_evaluate_teacher_from_the_zip_alone():
    """The shipped line-x teacher evaluates as its JSON says (921 over 20 episodes: > 800 on two)."""
    import json

    out = run_example("examples/evaluate_teacher.py", "--teacher", "point_mass-line-x", "--episodes", "2")
    result = json.loads(out.strip().splitlines()[-1])
    assert result["action_repeat"] == 1 and result["episodes"] == 2 and result["return_mean"] > 800, result
    bad = subprocess.run([sys.executable, "examples/evaluate_teacher.py", "--teacher", "point_mass-line-x", "--episodes", "0"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert bad.returncode != 0 and "--episodes must be >= 1, got 0" in bad.stderr
    bad = subprocess.run([sys.executable, "examples/evaluate_teacher.py", "--teacher", "point_mass-line-x", "--env-kwargs", "[1]"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert bad.returncode != 0 and "--env-kwargs must be a JSON object" in bad.stderr and "'[1]'" in bad.stderr


def test_checkpoint_diagnostics_reads_a_run(tmp_path):
    """One row per checkpoint, in step order, control steps = agent steps x action repeat; saturation in [0, 1]."""
    import csv

    import torch as th

    model = MOMPO("MlpPolicy", "mompo/point_mass-origin-v0", policy_kwargs=dict(net_arch=dict(pi=[8], qf=[8])))
    (tmp_path / "run" / "checkpoints").mkdir(parents=True)
    model.save(tmp_path / "run" / "checkpoints" / "teacher_20_steps")
    with th.no_grad():  # every mean component at 3: all saturated
        model.policy.actor.mean_head.weight.zero_()
        model.policy.actor.mean_head.bias.fill_(3.0)
    model.save(tmp_path / "run" / "checkpoints" / "teacher_100_steps")
    out = tmp_path / "diag.csv"
    run_example("examples/checkpoint_diagnostics.py", str(tmp_path / "run"), "--env", "mompo/point_mass-origin-v0",
                "--action-repeat", "1", "--episodes", "1", "--out", str(out))  # fmt: skip
    rows = list(csv.DictReader(out.read_text().splitlines()))
    assert [int(r["control_steps"]) for r in rows] == [20, 100]
    assert float(rows[0]["saturated"]) < 0.5 and float(rows[1]["saturated"]) == 1.0
    assert int(rows[1]["dims_saturated_90pct"]) == 2


@pytest.mark.parametrize("name", ["point_mass-line-x", "point_mass-line-y"])
def test_shipped_line_teachers_reach_their_line(name):
    assert name in mompo_teachers.available()
    info = mompo_teachers.info(name)
    assert info["evaluation"]["fraction_within_target"] >= 0.9
    model = MOMPO.load(mompo_teachers.path(name))
    env = gym.make(f"mompo/{name}-v0")
    axis = 0 if name.endswith("x") else 1
    for seed in range(3):
        obs, _ = env.reset(seed=100 + seed)
        for _ in range(1000):
            obs, _, terminated, truncated, _ = env.step(model.predict(obs, deterministic=True)[0])
            if terminated or truncated:
                break
        assert abs(obs[axis]) <= 0.015
    teacher = mompo_teachers.load(name)
    assert teacher.kind == "mompo" and teacher.observation_space.shape == (4,)


def test_unknown_teacher_name_lists_the_available_ones():
    with pytest.raises(KeyError, match="available"):
        mompo_teachers.path("no-such-teacher")
    from pathlib import Path

    shipped = {p.stem for p in (Path(mompo_teachers.__file__).parent / "zoo").glob("*.zip")}
    assert set(mompo_teachers.available()) == shipped and len(shipped) >= 4
    for name in mompo_teachers.available():
        # each shipped teacher's JSON names the algorithm that trained it (MOMPO's unless it says SAC's)
        assert mompo_teachers.load(name).kind == mompo_teachers.info(name).get("algo", "mompo")


@pytest.mark.parametrize("name", ["humanoid-stand", "humanoid-walk-upright-terminating"])
def test_shipped_humanoid_teachers_load_as_teachers(name):
    import torch as th

    teacher = mompo_teachers.load(name)
    assert teacher.observation_space.shape == (67,) and teacher.action_space.shape == (21,)
    env = gym.make(f"mompo/{name}-v0")
    obs, _ = env.reset(seed=0)
    log_prob = teacher.log_prob(th.as_tensor(obs[None]), th.zeros(1, 21))
    assert log_prob.shape == (1,) and th.isfinite(log_prob).all()
    assert "note" in mompo_teachers.info(name)


@pytest.mark.parametrize(("name", "axis"), [("point_mass-line-x", 0), ("point_mass-line-y", 1)])
def test_shipped_line_teachers_hold_still_at_the_origin(name, axis):
    """At rest at the origin (on its line) a line teacher's force along its line is small: it does not push along it
    with confidence (the previous teachers pushed 1.47 and 0.35 there, 4.6 and 0.4 stddevs), so the two compose."""
    import torch as th

    mean, stddev = mompo_teachers.load(name).distribution(th.zeros(1, 4))
    along = 1 - axis
    assert abs(float(mean[0, along])) <= 0.3, mean
    assert abs(float(mean[0, along])) <= 1.5 * float(stddev[0, along]), (mean, stddev)
