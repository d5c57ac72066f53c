"""Training throughput measurements: MADDPG updates/s, pushing env-steps/s, a run's summary.

The measurement code behind ``scripts/bench_training.py`` (which prints the tables).
"""

from __future__ import annotations

import csv
import statistics
import time
from pathlib import Path

import torch

from et_core.config import load_task_config
from et_core.maddpg import MADDPG, MADDPGConfig, ReplayBuffer
from et_core.tasks import make_env


def update_rate(
    batch_size: int, repeats: int, threads: int, bf16: bool = False, **learning
) -> float:
    """Median MADDPG updates/s; ``bf16``: under CPU autocast to bfloat16 (the learner's
    ``bf16_autocast``); ``learning``: other MADDPGConfig fields (e.g. the twin critics)."""
    torch.set_num_threads(threads)
    env = make_env("pushing", 1)
    config = MADDPGConfig(batch_size=batch_size, bf16_autocast=bf16, **learning)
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
