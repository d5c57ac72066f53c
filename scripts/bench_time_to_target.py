"""Time to target per pushing mode, read from the training logs (not a timed test).

    python scripts/bench_time_to_target.py                 # runs/pushing-<mode>-s<seed>/log.csv
    python scripts/bench_time_to_target.py --runs runs --seeds 0 1 2

For every mode and seed: the trainer's wall time (one core) and episode count at the first
validation check whose success reaches the mode's target (the issue's Table III targets), and
the best validation success of the run. Validation is 200 episodes on the validation seeds; the
shipped numbers come from the separate evaluation seeds (docs/results.md).
"""

from __future__ import annotations

import argparse
import csv
import statistics
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {"event": 0.98, "high": 0.98, "low": 0.85, "none": 0.80}
"""Validation success each mode must reach (Table III targets of the reproduction issue)."""


def first_reaching(log: Path, target: float) -> tuple[float | None, int | None, float]:
    """(wall s, episodes) at the first validation >= target (None if never), best success."""
    best, hit = 0.0, (None, None)
    with log.open(newline="") as stream:
        for row in csv.DictReader(stream):
            if not row.get("eval_success"):
                continue
            success = float(row["eval_success"])
            best = max(best, success)
            if hit[0] is None and success >= target:
                hit = (float(row["wall_s"]), int(row["episodes"]))
    return (*hit, best)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=ROOT / "runs")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args(argv)
    print("| mode | target | seed | time to target [min] | episodes | best validation |")
    print("|---|---:|---:|---:|---:|---:|")
    summary = []
    for mode, target in TARGETS.items():
        times = []
        for seed in args.seeds:
            log = args.runs / f"pushing-{mode}-s{seed}" / "log.csv"
            if not log.exists():
                continue
            wall, episodes, best = first_reaching(log, target)
            reached = wall is not None
            print(
                f"| {mode} | {target:.2f} | {seed} | {wall / 60:.1f} | {episodes:,} | {best:.3f} |"
                if reached
                else f"| {mode} | {target:.2f} | {seed} | not reached | | {best:.3f} |"
            )
            times.append(wall / 60 if reached else float("inf"))
        if times:
            summary.append((mode, statistics.median(times), sum(t < float("inf") for t in times)))
    print()
    print("| mode | median time to target over seeds [min] | seeds reaching it |")
    print("|---|---:|---:|")
    for mode, median, count in summary:
        shown = f"{median:.1f}" if median < float("inf") else "not reached"
        print(f"| {mode} | {shown} | {count} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
