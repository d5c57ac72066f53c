"""Batched simulator speed: pushing (eager, compiled) and VMAS transport as the peer.

The measurement code behind ``scripts/bench_sim.py`` (which prints the tables).
"""

from __future__ import annotations

import statistics
import time

import torch

from et_core.config import load_task_config
from et_core.tasks import make_env


def time_pushing(batch: int, compile_env: bool, steps: int, repeats: int) -> float:
    # A long episode so that a timed run never crosses an episode end.
    config = load_task_config("pushing", {"timing.episode_steps": 1_000_000})
    env = make_env(config, batch, comm_mode="event", compile=compile_env)
    env.reset(list(range(batch)))
    generator = torch.Generator().manual_seed(0)
    actions = torch.rand(batch, env.num_agents, env.action_dim, generator=generator) * 2 - 1
    for _ in range(3):  # warm-up (and compilation)
        env.step(actions)
    rates = []
    for _ in range(repeats):
        env.reset(list(range(batch)))
        start = time.perf_counter()
        for _ in range(steps):
            env.step(actions)
        rates.append(batch * steps / (time.perf_counter() - start))
    return statistics.median(rates)
