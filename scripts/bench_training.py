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
import csv
import statistics
import time
from pathlib import Path

import torch
from et_core.config import load_task_config
from et_core.maddpg import MADDPG, MADDPGConfig, ReplayBuffer
from et_core.tasks import make_env

ROOT = Path(__file__).resolve().parent.parent


def update_rate(
    batch_size: int, repeats: int, threads: int, bf16: bool = False, **learning
) -> float:
    """Median MADDPG updates/s; ``bf16``: under CPU autocast to bfloat16 (a measured lever,
    not what the trainer uses: its effect on learning is untested); ``learning``: other
    MADDPGConfig fields (e.g. the twin critics)."""
    torch.set_num_threads(threads)
    env = make_env("pushing", 1)
    config = MADDPGConfig(batch_size=batch_size, **learning)
    learner = MADDPG(3, env.obs_dim, env.state_dim, env.action_dim, 2, config)
    buffer = ReplayBuffer(
        50_000,
        3,
        env.state_dim,
        env.action_dim,
        env.held_mask_shape,
        env.observation_from_state,
    )
    buffer.size = buffer.capacity
    generator = torch.Generator().manual_seed(0)

    def update() -> None:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            learner.update(buffer.sample(batch_size, generator), generator)

    for _ in range(3):
        update()
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(10):
            update()
        rates.append(10 / (time.perf_counter() - start))
    return statistics.median(rates)


def env_rate(batch: int, repeats: int, threads: int) -> float:
    torch.set_num_threads(threads)
    config = load_task_config("pushing", {"timing.episode_steps": 1_000_000})
    env = make_env(config, batch, comm_mode="event")
    env.reset(list(range(batch)))
    actions = torch.zeros(batch, 3, env.action_dim)
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(50):
            env.step(actions)
        rates.append(batch * 50 / (time.perf_counter() - start))
    return statistics.median(rates)


def run_summary(run: Path, threshold: float) -> str:
    with (run / "log.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    if not rows:
        return f"| {run.name} | - | - | - | no rows |"
    last = rows[-1]
    wall = float(last["wall_s"])
    sps = int(last["env_steps"]) / wall
    ups = int(last["updates"]) / wall
    evals = [(float(r["wall_s"]), float(r["eval_success"])) for r in rows if r["eval_success"]]
    hit = next((t for t, s in evals if s >= threshold), None)
    if hit is not None:
        reached = f"{hit / 60:.1f} min"
    elif evals:
        best_t, best = max(evals, key=lambda e: e[1])
        reached = f"not reached (best {best:.2f} at {best_t / 60:.1f} min)"
    else:
        reached = "no evaluation"
    return f"| {run.name} | {wall / 60:.1f} | {sps:,.0f} | {ups:.1f} | {reached} |"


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
        "| minibatch | updates/s, the pushing recipe's learner (twin critics, actor every 2nd "
        "update, binary gate), float32 | per-sample rate [samples/s] |"
    )
    print("|---:|---:|---:|")
    recipe = {"twin_critics": True, "policy_delay": 2, "target_noise": 0.2, "comm_gate": "binary"}
    for batch in (256, 1024):
        rate = update_rate(batch, args.repeats, args.threads, **recipe)
        print(f"| {batch} | {rate:.1f} | {rate * batch:,.0f} |", flush=True)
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
