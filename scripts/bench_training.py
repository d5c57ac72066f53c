"""Benchmark training speed: update throughput, and time-to-threshold of real runs.

    python scripts/bench_training.py                         # update timing + runs/*/log.csv
    python scripts/bench_training.py --runs runs/pushing-event-s0 --threshold 0.97

Prints (1) MADDPG gradient updates/s at several minibatch sizes for pushing's networks (median of
``--repeats`` timings), (2) env-steps/s of the batched pushing simulator at the trainer's
parallel-episode count, and (3) for each run directory: training env-steps/s, updates/s, and the
wall time at which a periodic evaluation first reached ``--threshold`` success (or the best
reached).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import torch
from et_core import train
from et_core.bench.training import env_rate, run_summary, update_rate

ROOT = Path(__file__).resolve().parents[1]


def recipe_learning(name: str) -> dict:
    """Recipe ``name``'s MADDPGConfig fields as its training resolves them, less the two this
    benchmark varies (minibatch and precision)."""
    learning = dataclasses.asdict(
        train.build_config(train.parse_args(["--recipe", name, "--out", ""])).maddpg
    )
    return {k: v for k, v in learning.items() if k not in ("batch_size", "bf16_autocast")}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", nargs="*", default=None)
    parser.add_argument("--threshold", type=float, default=0.97)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    print(f"torch {torch.__version__}, {args.threads} thread(s), median of {args.repeats}")
    print()
    print(
        "| minibatch | MADDPG updates/s (3 agents, 4x64 actor and critic), float32 "
        "| bfloat16 autocast | ratio |"
    )
    print("|---:|---:|---:|---:|")
    for batch in (256, 1024, 4096):
        fp32 = update_rate(batch, args.repeats, args.threads)
        bf16 = update_rate(batch, args.repeats, args.threads, bf16=True)
        print(f"| {batch} | {fp32:.1f} | {bf16:.1f} | {bf16 / fp32:.2f} |", flush=True)
    print()
    print("| parallel episodes | pushing env-steps/s (event masking, 5 substeps) |")
    print("|---:|---:|")
    for batch in (16, 64, 256):
        print(f"| {batch} | {env_rate(batch, args.repeats, args.threads):,.0f} |", flush=True)
    print()
    print(
        "| minibatch | updates/s, the pushing-high recipe's learner (twin critics, actor every 2nd "
        "update, binary gate, 3-step targets), float32 | per-sample rate [samples/s] "
        "| bfloat16 autocast (``--bf16-autocast``) | ratio |"
    )
    print("|---:|---:|---:|---:|---:|")
    # Minibatch 8 is nearly all fixed cost (Python, dispatch, optimiser steps): what a smaller
    # minibatch or cheaper arithmetic cannot remove.
    recipe = recipe_learning("pushing-high")
    for batch in (8, 128, 256, 1024):
        rate = update_rate(batch, args.repeats, args.threads, **recipe)
        bf16 = update_rate(batch, args.repeats, args.threads, bf16=True, **recipe)
        print(
            f"| {batch} | {rate:.1f} | {rate * batch:,.0f} | {bf16:.1f} | {bf16 / rate:.2f} |",
            flush=True,
        )
    runs = (
        [Path(r) for r in args.runs]
        if args.runs is not None
        else sorted(p.parent for p in (ROOT / "runs").glob("*/log.csv"))
    )
    print()
    print(
        f"| run | training wall [min] | env-steps/s | updates/s | time to {args.threshold:.2f} "
        "success |"
    )
    print("|---|---:|---:|---:|---|")
    for run in runs:
        print(run_summary(run, args.threshold))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
