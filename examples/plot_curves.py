"""Plot evaluation curves (``eval.csv`` of ``python -m mompo_teachers.train --preset ...``).

    python examples/plot_curves.py --runs runs/humanoid-stand-s0 --labels "MOMPO small-budget, seed 0" \\
        --published humanoid-stand --out docs/results/humanoid-stand/curve.png

Two panels: deterministic evaluation return against control (env) steps and against wall
clock. ``--published humanoid-stand`` adds the published points of docs/humanoid.md (other
methods' curves read from their repositories, not run here), marked as such.

``--table`` prints, in place of the figure, a Markdown table of the humanoid issue's targets per run: the return
at the last evaluation inside ``--hours`` of wall clock, the first evaluation at or over ``--threshold`` (control
steps and hours), the return at ``--steps`` control steps and the best evaluation::

    python examples/plot_curves.py --runs docs/results/humanoid-stand/eval_run59-*.csv --labels "e2, seed 0" --table
"""

from __future__ import annotations

import csv
import dataclasses
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path

from mompo_sb3 import cli

#: Published mean returns at 100k / 500k / 1M env steps (../shared/HUMANOID_CPU.md; not run here).
PUBLISHED = {
    "humanoid-stand": {
        "plain SAC (SimBa repo)": [(1e5, 6), (5e5, 201), (1e6, 353)],
        "SimbaV2, UTD 1": [(1e5, 6), (5e5, 269), (1e6, 657)],
        "MR.Q": [(1e5, 6), (5e5, 642), (1e6, 868)],
    }
}


@dataclasses.dataclass
class Args:
    runs: list[Path] = dataclasses.field(
        metadata={"help": "run folders holding eval.csv, or eval CSV files (docs/results/.../eval_*.csv)"}
    )
    labels: list[str] | None = None
    published: str | None = dataclasses.field(default=None, metadata={"choices": list(PUBLISHED)})
    title: str = ""
    table: bool = dataclasses.field(
        default=False, metadata={"help": "print a Markdown table of the targets per run in place of the figure"}
    )
    threshold: float = dataclasses.field(default=600.0, metadata={"help": "--table: the return to reach"})
    hours: float = dataclasses.field(default=2.0, metadata={"help": "--table: the wall-clock budget"})
    steps: int = dataclasses.field(default=1_000_000, metadata={"help": "--table: the control-step budget"})
    legend: str = dataclasses.field(
        default="steps",
        metadata={"choices": ["steps", "below"], "help": "the legend inside the steps panel, or below both panels"},
    )
    out: Path = Path("outputs/curve.png")


def read(path: Path) -> dict[str, list[float]]:
    """A run's evaluations: ``path`` is a run folder (its ``eval.csv``) or an eval CSV file itself."""
    csv_path = path / "eval.csv" if path.is_dir() else path
    if not csv_path.is_file():
        raise SystemExit(f"no evaluations at {path}: expected a run folder holding eval.csv, or an eval CSV file")
    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    return {key: [float(r[key]) for r in rows] for key in rows[0]} if rows else {}


def targets_row(label: str, data: dict[str, list[float]], threshold: float, hours: float, steps: int) -> str:
    """One Markdown row of :func:`targets_table`; a run that stopped before ``steps`` says where it stopped."""

    def at(i: int) -> str:  # half up from the CSV's two decimals, as the docs round them (547.05 -> 547.1)
        ret = Decimal(repr(data["return_mean"][i])).quantize(Decimal("0.1"), ROUND_HALF_UP)
        return f"{ret} at {data['control_steps'][i] / 1000:.0f}k ({data['wall_s'][i] / 3600:.2f} h)"

    n = len(data.get("return_mean", []))
    if n == 0:
        return f"| {label} | no evaluations | | | |"
    in_budget = [i for i in range(n) if data["wall_s"][i] <= hours * 3600]
    reached = [i for i in range(n) if data["return_mean"][i] >= threshold]
    final = [i for i in range(n) if data["control_steps"][i] == steps]
    best = max(range(n), key=lambda i: data["return_mean"][i])
    last = n - 1
    return " | ".join([
        f"| {label}",
        at(in_budget[-1]) if in_budget else "none inside the budget",
        at(reached[0]) if reached else f"**not reached** (run to {data['control_steps'][last] / 1000:.0f}k)",
        at(final[0]) if final else f"not run (stopped at {data['control_steps'][last] / 1000:.0f}k)",
        f"{at(best)} |",
    ])  # fmt: skip


def targets_table(runs: dict[str, dict[str, list[float]]], threshold: float, hours: float, steps: int) -> str:
    """The targets per run (label -> evaluations, as :func:`read` returns them) as a Markdown table."""
    budget = f"{steps // 1_000_000}M" if steps % 1_000_000 == 0 else f"{steps / 1000:g}k"
    header = (
        f"| run | at the {hours:g}-hour mark | first >= {threshold:g} | at {budget} control steps | best |\n"
        "|---|---|---|---|---|"
    )
    rows = [targets_row(label, data, threshold, hours, steps) for label, data in runs.items()]
    return "\n".join([header, *rows])


def main(argv: list[str] | None = None) -> None:
    args = cli.parse_args(Args, __doc__, argv)
    labels = args.labels or [p.name for p in args.runs]
    if len(labels) != len(args.runs):
        raise SystemExit(f"{len(labels)} labels for {len(args.runs)} runs")
    if args.table:
        runs = {label: read(path) for path, label in zip(args.runs, labels, strict=True)}
        print(targets_table(runs, args.threshold, args.hours, args.steps))
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_lines = len(args.runs) + (len(PUBLISHED[args.published]) if args.published else 0)
    legend_height = 0.2 * ((n_lines + 1) // 2) + 0.1 if args.legend == "below" else 0.0  # inches, 2 columns
    height = 4.0 + legend_height
    fig, (by_steps, by_time) = plt.subplots(1, 2, figsize=(11, height), sharey=True)
    for path, label in zip(args.runs, labels, strict=True):
        data = read(path)
        if not data:
            continue
        by_steps.plot(data["control_steps"], data["return_mean"], marker="o", ms=3, label=label)
        by_time.plot([t / 3600 for t in data["wall_s"]], data["return_mean"], marker="o", ms=3, label=label)
    if args.published:
        for name, points in PUBLISHED[args.published].items():
            xs, ys = zip(*points, strict=True)
            by_steps.plot(xs, ys, ls=":", marker="x", label=f"{name} (published, not run here)")
    by_steps.set_xlabel("env (control) steps")
    by_time.set_xlabel("wall clock (hours, 2 CPU cores)")
    by_steps.set_ylabel("evaluation return (deterministic, 10 episodes)")
    for ax in (by_steps, by_time):
        ax.grid(alpha=0.3)
    if args.legend == "below":  # every line is on the steps panel (the published points too)
        handles, names = by_steps.get_legend_handles_labels()
        fig.legend(handles, names, fontsize=7, loc="lower center", ncol=2, frameon=False)
    else:
        by_steps.legend(fontsize=7)
    fig.suptitle(args.title)
    fig.tight_layout(rect=(0, legend_height / height, 1, 1))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
