"""Run a figure's trials: on Ray Tune (this machine's cores, or a cluster with ``address``), or serially.

Layout of a sweep folder (``OUT/FIGURE/SCALE/``): ``sweep.json`` (the trials), ``trials/ID/``
(each trial's ``eval.csv``, ``result.json``, ...), ``tune/`` (Ray Tune's experiment state, for
its restore), ``teachers/`` (teachers built for the sweep), then ``trials.csv``,
``aggregate.csv`` and the figures written by :mod:`mompo_sb3.experiments.analysis`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from mompo_sb3.experiments.config import ConfigError, Trial, expand, validate
from mompo_sb3.experiments.trial import read_result, run_trial

TUNE_NAME = "tune"


def sweep_dir(out: Path, figure: str, scale: str) -> Path:
    return Path(out).resolve() / figure / scale


def prepare(
    figure_name: str,
    scale: str = "small",
    seeds: int | None = None,
    grid: Mapping[str, Sequence[Any]] | None = None,
    out: Path = Path("outputs/experiments"),
    check_teachers: bool = True,
    budget: Mapping[str, int] | None = None,
    settings: Sequence[str] | None = None,
) -> tuple[list[Trial], Path]:
    """The figure's trials, validated, and its sweep folder (nothing is written before validation passes)."""
    from mompo_sb3.experiments.figures import get_figure

    figure = get_figure(figure_name)
    trials = expand(figure, scale, seeds=seeds, grid=grid, budget=budget, settings=settings)
    validate(trials, check_teachers=check_teachers)
    return trials, sweep_dir(out, figure.name, scale)


def write_sweep(root: Path, trials: Sequence[Trial]) -> None:
    """The sweep folder and its ``sweep.json`` (the trials it describes)."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "trials").mkdir(exist_ok=True)
    data = {"figure": trials[0].figure, "scale": trials[0].scale, "trials": [t.to_dict() for t in trials]}
    (root / "sweep.json").write_text(json.dumps(data, indent=1, default=str))


def load_sweep(root: Path) -> list[Trial]:
    path = root / "sweep.json"
    if not path.is_file():
        raise ConfigError(f"no sweep at {root} (no sweep.json): run it first")
    return [Trial.from_dict(t) for t in json.loads(path.read_text())["trials"]]


def run_serial(trials: Sequence[Trial], root: Path, threads: int = 1) -> dict[str, str]:
    """Trials one after the other in this process; a failing trial is recorded and the sweep goes on."""
    write_sweep(root, trials)
    status = {}
    for i, trial in enumerate(trials):
        print(f"[{i + 1}/{len(trials)}] {trial.trial_id}", flush=True)
        try:
            run_trial(trial, root / "trials" / trial.trial_id, threads=threads, cache_dir=root / "teachers")
            status[trial.trial_id] = "done"
        except Exception as err:  # recorded in its result.json by run_trial
            print(f"  failed: {type(err).__name__}: {err}", flush=True)
            status[trial.trial_id] = "failed"
    return status


def _tune_trainable(config: dict) -> None:
    from ray import tune

    trial = Trial.from_dict(config["trial"])
    root = Path(config["root"])
    run_trial(trial, root / "trials" / trial.trial_id, report=tune.report, threads=int(config["threads"]),
              cache_dir=root / "teachers")  # fmt: skip


def run_ray(
    trials: Sequence[Trial],
    root: Path,
    address: str | None = None,
    cpus: int | None = None,
    threads: int = 1,
    verbose: int = 1,
) -> dict[str, str]:
    """The trials as a Ray Tune grid (1 trial per ``threads`` CPUs). A sweep killed midway resumes with
    Tune's own restore (unfinished trials rerun, finished ones kept); a grown grid (more seeds) runs as
    a new Tune experiment in which the finished trials return at once from their ``result.json``."""
    try:
        import ray
        from ray import tune
    except ImportError as err:
        raise ImportError('Ray Tune is an optional extra: pip install -e ".[ray]" (or run with --no-ray)') from err

    write_sweep(root, trials)
    os.environ.setdefault("RAY_CHDIR_TO_TRIAL_DIR", "0")  # trials keep the driver's working directory
    if not ray.is_initialized():
        if address is not None:
            ray.init(address=address)
        else:
            ray.init(num_cpus=cpus or os.cpu_count() or 1, include_dashboard=False, object_store_memory=128 * 1024**2,
                     configure_logging=False)  # fmt: skip
    trainable = tune.with_resources(_tune_trainable, {"cpu": threads})
    ids = [t.trial_id for t in trials]
    ids_file = root / "tune_trials.json"

    def trial_name(tune_trial) -> str:
        return Trial.from_dict(tune_trial.config["trial"]).trial_id

    experiment = root / TUNE_NAME
    same_grid = ids_file.is_file() and json.loads(ids_file.read_text()) == ids
    if same_grid and tune.Tuner.can_restore(str(experiment)):
        print(f"resuming the Tune experiment {experiment}", flush=True)
        tuner = tune.Tuner.restore(str(experiment), trainable, resume_unfinished=True, resume_errored=False)
    else:
        name = TUNE_NAME
        if experiment.exists():  # a different grid: a fresh Tune experiment beside the old one
            k = 2
            while (root / f"{TUNE_NAME}-{k}").exists():
                k += 1
            name = f"{TUNE_NAME}-{k}"
        ids_file.write_text(json.dumps(ids))
        tuner = tune.Tuner(
            trainable,
            param_space={
                "trial": tune.grid_search([json.loads(json.dumps(t.to_dict(), default=str)) for t in trials]),
                "root": str(root),
                "threads": threads,
            },
            tune_config=tune.TuneConfig(trial_name_creator=trial_name, trial_dirname_creator=trial_name),
            run_config=tune.RunConfig(
                name=name,
                storage_path=str(root),
                verbose=verbose,
                failure_config=tune.FailureConfig(max_failures=0, fail_fast=False),
            ),  # fmt: skip
        )
    tuner.fit()
    status = {}
    for trial in trials:
        result = read_result(root / "trials" / trial.trial_id)
        status[trial.trial_id] = result["status"] if result else "not run"
    return status
