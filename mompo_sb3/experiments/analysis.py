"""Aggregate a sweep's trials and draw its figures.

Per setting variant and evaluation point: the number of seeds, the mean, a 95% bootstrap confidence
interval of the mean (``scipy.stats.bootstrap``, percentile method, 10,000 resamples, seeded) and,
with >= 10 seeds, the interquartile mean (``scipy.stats.trim_mean(x, 0.25)``, as rliable's IQM).
Only trials whose ``result.json`` says ``done`` count; failed ones are listed in ``trials.csv``.
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mompo_sb3.experiments.config import Trial, grid_label, slug
from mompo_sb3.experiments.trial import read_result

IQM_MIN_SEEDS = 10


def mean_ci(
    values: Sequence[float], confidence: float = 0.95, n_resamples: int = 10_000, seed: int = 0
) -> tuple[float, float, float]:
    """(mean, low, high): the mean and its bootstrap confidence interval (NaN bounds for fewer than 2 values)."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(x.mean())
    if x.size < 2:
        return mean, math.nan, math.nan
    if np.all(x == x[0]):
        return mean, mean, mean
    from scipy.stats import bootstrap

    options = dict(confidence_level=confidence, n_resamples=n_resamples, method="percentile")
    try:
        res = bootstrap((x,), np.mean, rng=np.random.default_rng(seed), **options)
    except TypeError:  # SciPy < 1.15 names the generator random_state
        res = bootstrap((x,), np.mean, random_state=np.random.default_rng(seed), **options)
    return mean, float(res.confidence_interval.low), float(res.confidence_interval.high)


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean (the mean of the middle 50%); NaN below :data:`IQM_MIN_SEEDS` values."""
    from scipy.stats import trim_mean

    x = np.asarray(values, dtype=float)
    return float(trim_mean(x, 0.25)) if x.size >= IQM_MIN_SEEDS else math.nan


def read_eval(path: Path) -> list[dict[str, float]]:
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items() if v not in ("", None)} for row in csv.DictReader(f)]


def collect(root: Path, trials: Sequence[Trial]) -> tuple[dict[str, dict[int, list[dict]]], list[dict[str, Any]]]:
    """({variant: {seed: eval rows}} of finished trials, one status row per trial)."""
    curves: dict[str, dict[int, list[dict]]] = defaultdict(dict)
    status_rows = []
    for trial in trials:
        tdir = root / "trials" / trial.trial_id
        result = read_result(tdir)
        status = result["status"] if result else ("running" if (tdir / "eval.csv").is_file() else "not run")
        row: dict[str, Any] = {"trial_id": trial.trial_id, "variant": trial.variant, "seed": trial.seed, "status": status,
                               "error": (result or {}).get("error", ""), "wall_s": round((result or {}).get("wall_s", math.nan), 1)}  # fmt: skip
        if status == "done":
            rows = read_eval(tdir / "eval.csv")
            curves[trial.variant][trial.seed] = rows
            row["final_return"] = rows[-1].get("return_mean", math.nan)
        status_rows.append(row)
    return curves, status_rows


def aggregate_curves(curves: dict[str, dict[int, list[dict]]], metrics: Sequence[str]) -> list[dict[str, Any]]:
    """One row per (variant, evaluation point, metric) over the seeds that reached that point."""
    out = []
    for variant, by_seed in curves.items():
        points: dict[float, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
        for rows in by_seed.values():
            for r in rows:
                for name in ("wall_s", *metrics):
                    if name in r:
                        points[r["control_steps"]][name].append(r[name])
        for steps in sorted(points):
            for metric in metrics:
                vals = points[steps].get(metric, [])
                if not vals:
                    continue
                mean, low, high = mean_ci(vals)
                out.append({"variant": variant, "control_steps": int(steps), "metric": metric, "n_seeds": len(vals),
                            "mean": mean, "ci_low": low, "ci_high": high, "iqm": iqm(vals),
                            "wall_s_mean": float(np.mean(points[steps]["wall_s"]))})  # fmt: skip
    return out


def _metrics_of(curves: dict[str, dict[int, list[dict]]]) -> list[str]:
    names: list[str] = []
    for by_seed in curves.values():
        for rows in by_seed.values():
            for key in rows[-1]:
                if key in ("control_steps", "agent_steps", "wall_s", "updates", "return_std") or key[-1].isdigit():
                    continue
                if key not in names:
                    names.append(key)
    return names


def _write_csv(path: Path, rows: list[dict]) -> None:
    fields: list[str] = []
    for r in rows:
        fields += [k for k in r if k not in fields]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)


def analyse(root: Path, trials: Sequence[Trial] | None = None, title: str = "") -> dict[str, Any]:
    """Write ``trials.csv``, ``aggregate.csv`` and the figures of a sweep folder; returns the aggregate rows."""
    from mompo_sb3.experiments.sweep import load_sweep

    trials = list(trials) if trials is not None else load_sweep(root)
    curves, status_rows = collect(root, trials)
    _write_csv(root / "trials.csv", status_rows)
    metrics = _metrics_of(curves)
    rows = aggregate_curves(curves, metrics)
    if rows:
        _write_csv(root / "aggregate.csv", rows)
    figures = []
    if rows:
        figures += plot_curves(root, rows, metrics, title or trials[0].figure)
        panels = panels_of(trials)
        if len(set(panels.values())) > 1 and "return_mean" in metrics:  # one curve PNG per panel too
            for panel in dict.fromkeys(panels.values()):
                in_panel = [r for r in rows if panels.get(r["variant"]) == panel]
                if not in_panel:  # no trial of that panel has finished
                    continue
                figures += plot_curves(root, in_panel, ["return_mean"], f"{title or trials[0].figure} [{panel}]",
                                       suffix=f"_{slug(panel)}")  # fmt: skip
    if any("final_distance" in t.measures for t in trials):
        figures += plot_trajectories(root, trials)
    return {"rows": rows, "trials": status_rows, "figures": figures}


def _pyplot():
    """matplotlib's pyplot on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def panels_of(trials: Sequence[Trial]) -> dict[str, str]:
    """{variant: its panel}: the grid values other than ``teacher_epsilon`` (the paper's colours within a panel)."""
    return {
        t.variant: ",".join(grid_label(k, v) for k, v in t.grid_values.items() if k != "teacher_epsilon") or "all"
        for t in trials
    }


def plot_curves(root: Path, rows: list[dict], metrics: Sequence[str], title: str, suffix: str = "") -> list[Path]:
    """One PNG per metric (``METRIC{suffix}.png``): mean and 95% CI per variant, against env steps and against wall
    clock."""
    plt = _pyplot()

    written = []
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    colors = plt.get_cmap("tab10")
    for metric in metrics:
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
        for i, variant in enumerate(variants):
            pts = [r for r in rows if r["variant"] == variant and r["metric"] == metric]
            if not pts:
                continue
            n = max(p["n_seeds"] for p in pts)
            steps = np.array([p["control_steps"] for p in pts], dtype=float)
            wall = np.array([p["wall_s_mean"] for p in pts]) / 60.0
            mean = np.array([p["mean"] for p in pts])
            low = np.array([p["ci_low"] for p in pts])
            high = np.array([p["ci_high"] for p in pts])
            for ax, x in zip(axes, (steps, wall), strict=True):
                ax.plot(x, mean, color=colors(i % 10), lw=1.8, label=f"{variant} (n={n})")
                ax.fill_between(x, low, high, color=colors(i % 10), alpha=0.2, lw=0)
        axes[0].set_xlabel("environment (control) steps")
        axes[1].set_xlabel("wall clock (minutes, mean over seeds)")
        axes[0].set_ylabel(metric)
        axes[0].legend(fontsize=7)
        fig.suptitle(f"{title}: {metric}, mean and 95% bootstrap CI over seeds", fontsize=10)
        fig.tight_layout()
        path = root / f"{metric}{suffix}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def plot_trajectories(root: Path, trials: Sequence[Trial]) -> list[Path]:
    """The final evaluation's point_mass trajectories, one panel per finished trial (seed)."""
    plt = _pyplot()

    written = []
    for variant in dict.fromkeys(t.variant for t in trials):
        done = [t for t in trials if t.variant == variant and (root / "trials" / t.trial_id / "trajectories.csv").is_file()]
        if not done:
            continue
        cols = min(5, len(done))
        nrows = -(-len(done) // cols)
        fig, axes = plt.subplots(nrows, cols, figsize=(2.6 * cols, 2.7 * nrows), sharex=True, sharey=True, squeeze=False)
        for ax in axes.flat[len(done) :]:
            ax.axis("off")
        for ax, trial in zip(axes.flat, done, strict=False):
            with open(root / "trials" / trial.trial_id / "trajectories.csv", newline="") as f:
                pts = list(csv.DictReader(f))
            finals = []
            for ep in sorted({int(p["episode"]) for p in pts}):
                xy = np.array([[float(p["x"]), float(p["y"])] for p in pts if int(p["episode"]) == ep])
                ax.plot(xy[:, 0], xy[:, 1], lw=1.0)
                ax.plot(xy[0, 0], xy[0, 1], "o", ms=2.5, color="k")
                finals.append(float(np.linalg.norm(xy[-1])))
            ax.plot(0, 0, "r*", ms=8)
            ax.set_xlim(-0.31, 0.31)
            ax.set_ylim(-0.31, 0.31)
            ax.set_aspect("equal")
            ax.set_title(f"seed {trial.seed}: median {np.median(finals):.3f} m", fontsize=8)
        fig.suptitle(f"{variant}: final evaluation trajectories (start o, origin *)", fontsize=9)
        fig.tight_layout()
        path = root / f"trajectories_{slug(variant)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def first_crossing(rows: list[dict], variant: str, metric: str, threshold: float) -> dict | None:
    """The first evaluation point at which ``variant``'s mean of ``metric`` reaches ``threshold`` (None if never)."""
    pts = sorted((r for r in rows if r["variant"] == variant and r["metric"] == metric), key=lambda r: r["control_steps"])
    return next((r for r in pts if r["mean"] >= threshold), None)


def crossing_report(rows: list[dict], metric: str, threshold: float) -> list[str]:
    """Per variant: where its mean curve first reaches ``threshold``, and every variant's CI at that point."""
    lines = []
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    last_step = {v: max(r["control_steps"] for r in rows if r["variant"] == v) for v in variants}
    for variant in variants:
        hit = first_crossing(rows, variant, metric, threshold)
        if hit is None:
            lines.append(f"- {variant}: mean {metric} never reaches {threshold:g} (up to {last_step[variant]} steps)")
            continue
        others = [
            r for r in rows if r["metric"] == metric and r["control_steps"] == hit["control_steps"] and r["variant"] != variant
        ]
        at = "; ".join(f"{r['variant']} {r['mean']:.1f} [{r['ci_low']:.1f}, {r['ci_high']:.1f}]" for r in others)
        lines.append(f"- {variant}: mean reaches {threshold:g} at {hit['control_steps']} steps "
                     f"({hit['mean']:.1f} [{hit['ci_low']:.1f}, {hit['ci_high']:.1f}]); there: {at}")  # fmt: skip
    return lines


def final_distance_report(root: Path, trials: Sequence[Trial]) -> list[str]:
    """Per variant: the last evaluation's final distances pooled over seeds (median) and each seed's median."""
    lines = []
    for variant in dict.fromkeys(t.variant for t in trials):
        per_seed = {}
        for t in trials:
            result = read_result(root / "trials" / t.trial_id)
            if t.variant != variant or not result or result.get("status") != "done":
                continue
            final = result["final"]
            per_seed[t.seed] = [v for k, v in final.items() if k.startswith("final_distance_") and k[-1].isdigit()]
        if not per_seed:
            continue
        pooled = np.concatenate([np.asarray(v, dtype=float) for v in per_seed.values()])
        medians = {s: float(np.median(v)) for s, v in sorted(per_seed.items())}
        worst = max(medians.values())
        lines.append(f"- {variant}: {len(per_seed)} seeds, {pooled.size} episodes: median final distance "
                     f"{np.median(pooled):.4f} m (mean {pooled.mean():.4f}), {np.mean(pooled <= 0.015):.0%} within 0.015 m; "
                     f"per-seed medians {', '.join(f'{m:.3f}' for m in medians.values())} (largest {worst:.3f})")  # fmt: skip
    return lines
