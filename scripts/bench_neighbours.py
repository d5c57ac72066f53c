"""Benchmark what a training on the other core costs: a recipe's updates/s alone and beside others.

    python scripts/bench_neighbours.py                  # pushing-none beside each partner
    python scripts/bench_neighbours.py --target pushing-high --partners transport-high pushing-low

Each measurement starts the target recipe's training (seed 0) and, unless it is measured alone,
one partner training (seed 1) at the same moment, one core each (the recipes' ``--threads 1``).
Both stop when the target has trained ``--train-s`` seconds on its own clock (``--max-wall-s``).
The rate is the median updates/s of the target's logged batches in the second half of that
time, when both runs are past their update-free warm-up (``--learning-starts``). The table gives
the median over ``--repeats`` measurements and the ratio to the target alone. Run it on a quiet
machine: anything else running takes its share of the two cores.

This is what decides ``et_core.reproduce.schedule``: which runs may share the machine with the
ones whose time to target is tight.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from et_core.recipes import RECIPES

PARTNERS = ["transport-high", "pushing-none", "pushing-low", "pushing-high"]


def train(recipe: str, seed: int, out: Path, wall_s: float) -> subprocess.Popen:
    """Start a training; its stderr goes to ``<out>.err`` (a pipe nobody reads could fill and
    stall it)."""
    with open(f"{out}.err", "w") as err:  # the child keeps its own copy of the descriptor
        return subprocess.Popen(
            [sys.executable, "-m", "et_core.train", "--recipe", recipe, "--seed", str(seed),
             "--out", str(out), "--max-wall-s", str(wall_s), "--no-progress"],
            stdout=subprocess.DEVNULL,
            stderr=err,
        )  # fmt: skip


def steady_updates_per_s(log: Path, train_s: float) -> float:
    """Median updates/s of the batches logged in the second half of ``train_s``."""
    rows = [r for r in csv.DictReader(log.open()) if float(r["wall_s"]) > train_s / 2]
    rates = [float(r["updates_per_s"]) for r in rows if float(r["updates_per_s"] or 0) > 0]
    if not rates:
        raise RuntimeError(f"{log}: no updates in the second half; raise --train-s")
    return statistics.median(rates)


def measure(target: str, partner: str | None, train_s: float, work: Path) -> float:
    """The target's steady updates/s beside ``partner`` (None: alone)."""
    out = Path(tempfile.mkdtemp(dir=work))
    other = train(partner, 1, out / "partner", 10 * train_s) if partner else None
    main = train(target, 0, out / "target", train_s)
    main.wait()
    if other is not None:
        other.terminate()
        other.wait(30)
    if main.returncode != 0:
        last = (Path(f"{out / 'target'}.err").read_text().strip().splitlines() or [""])[-1]
        raise RuntimeError(f"{target} failed: {last}")
    return steady_updates_per_s(out / "target" / "log.csv", train_s)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", default="pushing-none", choices=list(RECIPES))
    parser.add_argument("--partners", nargs="+", default=PARTNERS, choices=list(RECIPES))
    parser.add_argument(
        "--train-s", type=float, default=150.0, help="the target's training time [s]"
    )
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    cases: list[str | None] = [None, *args.partners]
    rates: dict[str | None, list[float]] = {case: [] for case in cases}
    with tempfile.TemporaryDirectory(prefix="bench-neighbours-") as work:
        for _ in range(args.repeats):  # interleaved, so a drift of the host hits every case
            for case in cases:
                rates[case].append(measure(args.target, case, args.train_s, Path(work)))
                print(f"{case or 'alone'}: {rates[case][-1]:.1f} updates/s", flush=True)
    alone = statistics.median(rates[None])
    print()
    print(f"| {args.target} beside | updates/s (each run) | median | ratio to alone |")
    print("|---|---|---:|---:|")
    for case in cases:
        median = statistics.median(rates[case])
        each = " / ".join(f"{r:.1f}" for r in rates[case])
        print(f"| {case or 'nothing (alone)'} | {each} | {median:.1f} | {median / alone:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
