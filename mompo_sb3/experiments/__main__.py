"""python -m mompo_sb3.experiments list | run FIGURE | plot FIGURE | status FIGURE"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mompo_sb3.experiments.config import ConfigError, expand
from mompo_sb3.experiments.figures import FIGURES, get_figure


def _grid(items: list[str]) -> dict[str, list]:
    grid = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ConfigError(f"--grid {item!r}: expected KEY=[V1, V2, ...] (a JSON list)")
        try:
            values = json.loads(value)
        except json.JSONDecodeError:
            raise ConfigError(f"--grid {item!r}: the values must be a JSON list, e.g. {key}=[0.01, 0.1]") from None
        grid[key] = values if isinstance(values, list) else [values]
    return grid


def _summary(result: dict, metric: str) -> str:
    rows = [r for r in result["rows"] if r["metric"] == metric]
    last: dict[str, dict] = {}
    for r in rows:
        last[r["variant"]] = r
    lines = [f"| variant | steps | seeds | {metric} mean | 95% CI | IQM |", "|---|---|---|---|---|---|"]
    for variant, r in last.items():
        lines.append(f"| {variant} | {r['control_steps']} | {r['n_seeds']} | {r['mean']:.4g} | "
                     f"[{r['ci_low']:.4g}, {r['ci_high']:.4g}] | {r['iqm']:.4g} |")  # fmt: skip
    done = sum(t["status"] == "done" for t in result["trials"])
    failed = [t for t in result["trials"] if t["status"] == "failed"]
    lines.append(f"\n{done}/{len(result['trials'])} trials done, {len(failed)} failed")
    lines += [f"  failed {t['trial_id']}: {t['error']}" for t in failed]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mompo_sb3.experiments", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="the figures, their settings and trial counts")
    for name in ("run", "plot", "status"):
        p = sub.add_parser(name)
        p.add_argument("figure", help="a figure name (see `list`)")
        p.add_argument("--scale", default="small", help="small (this machine) or paper (a cluster)")
        p.add_argument("--seeds", type=int, default=None, help="seeds per setting (default: the scale's)")
        p.add_argument("--grid", action="append", default=[], metavar="KEY=JSON_LIST", help="override a grid key's values")
        p.add_argument("--steps", type=int, default=None, help="env steps per trial (default: the scale's)")
        p.add_argument("--eval-every", type=int, default=None, help="env steps between evaluations (default: the scale's)")
        p.add_argument("--eval-episodes", type=int, default=None)
        p.add_argument("--checkpoint-every", type=int, default=None, metavar="STEPS",
                       help="env steps between a trial's checkpoints, from which a killed trial resumes when run "
                       "again (0: none; default: the scale's, every evaluation for the humanoid figures)")  # fmt: skip
        p.add_argument("--out", type=Path, default=Path("outputs/experiments"))
        if name == "run":
            p.add_argument("--address", default=None, help="a Ray cluster's address (default: a local Ray on this machine)")
            p.add_argument("--cpus", type=int, default=None, help="CPUs of the local Ray (default: all)")
            p.add_argument("--threads", type=int, default=1, help="torch threads (and Ray CPUs) per trial")
            p.add_argument("--no-ray", action="store_true", help="run the trials one after the other in this process")
            p.add_argument("--setting", action="append", default=None, metavar="LABEL",
                           help="run only this setting's trials (its label, as `list` shows; repeatable); "
                           "the folder's tables and figures still cover the whole figure")  # fmt: skip
            p.add_argument("--only-seed", type=int, action="append", default=None, metavar="SEED",
                           help="run only this seed's trials (repeatable): e.g. one process per seed, side by side, "
                           "into one folder")  # fmt: skip
    args = parser.parse_args(argv)
    try:
        if args.command == "list":
            for fig in FIGURES.values():
                counts = ", ".join(f"{scale}: {len(expand(fig, scale))} trials" for scale in fig.scales)
                print(f"{fig.name}\n    {fig.title}\n    {counts}")
                print("    settings: " + "; ".join(repr(s.label) for s in fig.settings))
            return 0
        from mompo_sb3.experiments.analysis import analyse, crossing_report, final_distance_report
        from mompo_sb3.experiments.sweep import prepare, run_ray, run_serial, write_sweep

        figure = get_figure(args.figure)
        budget = {"steps": args.steps, "eval_every": args.eval_every, "eval_episodes": args.eval_episodes,
                  "checkpoint_every": args.checkpoint_every}  # fmt: skip
        common = {"seeds": args.seeds, "grid": _grid(args.grid), "out": args.out, "budget": budget}
        subset = args.setting if args.command == "run" else None
        # the whole figure's trials: what the sweep folder's tables and figures describe
        trials, root = prepare(args.figure, args.scale, check_teachers=args.command == "run" and subset is None, **common)
        if args.command != "run" and not (root / "sweep.json").is_file():
            raise ConfigError(f"no sweep of {figure.name!r} at scale {args.scale!r} in {root}: run it first")
        if args.command == "run":
            selected = trials if subset is None else prepare(args.figure, args.scale, settings=subset, **common)[0]
            if args.only_seed is not None:
                seeds = sorted({t.seed for t in trials})
                bad = [s for s in args.only_seed if s not in seeds]
                if bad:
                    raise ConfigError(f"--only-seed {bad[0]}: the sweep's seeds are {seeds} (use --seeds for more)")
                selected = [t for t in selected if t.seed in args.only_seed]
            print(f"{figure.name} ({args.scale}): {len(selected)} of {len(trials)} trials -> {root}", flush=True)
            if args.no_ray:
                run_serial(selected, root, threads=args.threads)
            else:
                run_ray(selected, root, address=args.address, cpus=args.cpus, threads=args.threads)
            write_sweep(root, trials)
        result = analyse(root, trials, title=figure.title)
        print(_summary(result, figure.metric))
        if figure.threshold is not None and result["rows"]:
            print("\n".join(crossing_report(result["rows"], figure.metric, figure.threshold)))
        if "final_distance" in figure.measures:
            print("\n".join(final_distance_report(root, trials)))
        for path in result["figures"]:
            print(f"wrote {path}")
        return 0
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
