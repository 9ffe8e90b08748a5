"""Copy one run's results from runs/ into docs/results/humanoid-stand/ (what gets committed).

    python docs/results/humanoid-stand/scripts/export_run.py runs/humanoid-stand-s2-run50-simba-narrow-2threads \
        run50-simba-narrow-2threads_s2

writes ``eval_<name>.csv`` (the run's eval.csv as is) and ``train_log_<name>.csv`` (its progress.csv followed by
the progress.csv of every ``resumed_at_*`` segment, in the order they were resumed, under one header: the union
of their columns, the first segment's order first). Checkpoints and replay buffers stay in runs/.
"""

from __future__ import annotations

import argparse
import csv
import shutil
from pathlib import Path

OUT = Path(__file__).resolve().parents[1]


def segments(run: Path) -> list[Path]:
    """progress.csv of the first segment, then of each resume (``resumed_at_<agent steps>``, teachers/train.py)."""
    resumed = sorted(run.glob("resumed_at_*/progress.csv"), key=lambda p: int(p.parent.name.split("_")[-1]))
    return [run / "progress.csv", *resumed]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=Path, help="the run's folder (runs/<run-name>)")
    parser.add_argument("name", help="suffix of the committed files: eval_<name>.csv, train_log_<name>.csv")
    args = parser.parse_args()
    eval_csv = args.run / "eval.csv"
    if not eval_csv.is_file():
        raise SystemExit(f"{eval_csv} does not exist: is {args.run} a run folder of mompo_teachers.train?")
    shutil.copyfile(eval_csv, OUT / f"eval_{args.name}.csv")
    rows: list[dict[str, str]] = []
    header: list[str] = []
    for path in segments(args.run):
        if not path.is_file():
            continue
        with path.open(newline="") as f:
            reader = csv.DictReader(f)
            header += [c for c in reader.fieldnames or [] if c not in header]
            rows += list(reader)
    with (OUT / f"train_log_{args.name}.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=header, restval="")
        writer.writeheader()
        writer.writerows(rows)
    print(
        f"eval_{args.name}.csv: {sum(1 for _ in eval_csv.open()) - 1} evaluations; train_log_{args.name}.csv: {len(rows)} rows"
    )


if __name__ == "__main__":
    main()
