"""Time to target per pushing mode, read from the training logs (not a timed test).

    python scripts/bench_time_to_target.py                 # runs/pushing-<mode>-s<seed>/log.csv
    python scripts/bench_time_to_target.py --runs runs --seeds 0 1 2

For every mode and seed: the trainer's wall time (one core) and episode count at the first
validation check whose success reaches the mode's target (the issue's Table III targets; for
pushing-event also C <= 130, Table IV), plus, for a warm-started run (pushing-event), the whole
training time of the run it started from, and the best validation success of the run. Validation is 200 episodes on the validation seeds; the
shipped numbers come from the separate evaluation seeds (docs/results.md).
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {"event": 0.98, "high": 0.98, "low": 0.85, "none": 0.80}
"""Validation success each mode must reach (Table III targets of the reproduction issue)."""
COMM_TARGETS = {"event": 130.0}
"""Validation C a mode must also be at or below (Table IV: the paper's C for pushing-event)."""


def first_reaching(
    log: Path, target: float, max_comm: float = float("inf")
) -> tuple[float | None, int | None, float]:
    """(wall s, episodes) at the first validation with success >= target and C <= max_comm
    (None if never), and the best validation success."""
    best, hit = 0.0, (None, None)
    with log.open(newline="") as stream:
        for row in csv.DictReader(stream):
            if not row.get("eval_success"):
                continue
            success = float(row["eval_success"])
            best = max(best, success)
            reached = success >= target and float(row["eval_comm_cost"]) <= max_comm
            if hit[0] is None and reached:
                hit = (float(row["wall_s"]), int(row["episodes"]))
    return (*hit, best)


def source_wall_s(run: Path) -> float:
    """The trainer time of the run that ``run`` was warm-started from (its ``--init-from``
    checkpoint's run, trained to its end first), or 0.0: a warm-started policy's time to
    target includes its source's."""
    for name in ("policy-best", "policy"):
        meta = run / name / "policy.json"
        if meta.exists():
            init_from = json.loads(meta.read_text())["train_config"].get("init_from")
            if not init_from:
                return 0.0
            with (ROOT / init_from).parent.joinpath("log.csv").open(newline="") as stream:
                return float(list(csv.DictReader(stream))[-1]["wall_s"])
    return 0.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=ROOT / "runs")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args(argv)
    print("| mode | target | seed | time to target [min] | of which its warm-start source "
          "| episodes | best validation |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|")
    summary = []
    for mode, target in TARGETS.items():
        times = []
        label = f"{target:.2f}" + (
            f", C <= {COMM_TARGETS[mode]:.0f}" if mode in COMM_TARGETS else ""
        )
        for seed in args.seeds:
            run = args.runs / f"pushing-{mode}-s{seed}"
            if not (run / "log.csv").exists():
                continue
            wall, episodes, best = first_reaching(
                run / "log.csv", target, COMM_TARGETS.get(mode, float("inf"))
            )
            source = source_wall_s(run)
            reached = wall is not None
            total = (wall + source) / 60 if reached else float("inf")
            print(
                f"| {mode} | {label} | {seed} | {total:.1f} | {source / 60:.1f} "
                f"| {episodes:,} | {best:.3f} |"
                if reached
                else f"| {mode} | {label} | {seed} | not reached | {source / 60:.1f} "
                f"| | {best:.3f} |"
            )
            times.append(total)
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
