"""The ROS 2 graph's speed: lockstep episodes, control latency, CPU per node at real time.

The measurement code behind ``scripts/bench_graph.py`` (which prints the tables).
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

import numpy as np
from et_core.evaluate import EVAL_SEED_BASE
from et_core.names import AGENT_STEPS, BROADCAST, in_namespace

from et_graph.graph import Graph, GraphOptions


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q)) if values else float("nan")


def lockstep_run(
    policy: str,
    episodes: int,
    mocap_rate: float,
    out: Path,
    teams: int = 1,
    agents_per_process: int = 1,
) -> dict:
    """Lockstep episodes: speed (simulated s per wall s) and control latency; logs under
    ``out``."""
    from et_interfaces.msg import AgentStep, PayloadBroadcast
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    graph = Graph(
        GraphOptions(
            policy=policy,
            mocap_rate_hz=mocap_rate,
            log_dir=str(out / f"logs_{teams}"),
            teams=teams,
            agents_per_process=agents_per_process,
        )
    )
    graph.start()
    broadcast_at: dict[tuple[int, int], float] = {}
    answers: dict[tuple[int, int], list[float]] = {}
    agent_latency: list[float] = []

    def on_broadcast(msg) -> None:
        broadcast_at.setdefault((msg.episode, msg.step), time.perf_counter())

    def on_step(msg) -> None:
        answers.setdefault((msg.episode, msg.step), []).append(time.perf_counter())
        agent_latency.append(msg.latency_ms)

    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    try:
        ns = graph.team_namespace(0)  # latency is measured on team 0
        graph.node.create_subscription(
            PayloadBroadcast, in_namespace(ns, BROADCAST), on_broadcast, qos
        )
        graph.node.create_subscription(AgentStep, in_namespace(ns, AGENT_STEPS), on_step, qos)
        graph.wait_ready()
        speeds = []
        period = graph.config.timing.control_period_s * graph.config.timing.episode_steps
        for k in range(episodes):
            report = graph.run_episode(k, EVAL_SEED_BASE + k)
            speeds.append(period / report.wall_s)
    finally:
        graph.stop()
    n = graph.num_agents
    latency = [
        (max(times) - broadcast_at[key]) * 1e3
        for key, times in answers.items()
        if key in broadcast_at and len(times) >= n
    ]
    return {"speed": statistics.median(speeds), "latency": latency, "agent": agent_latency}


def realtime_cpu(policy: str, seconds: float, out: Path) -> dict[str, float]:
    """CPU per node [% of one core] over ``seconds`` of a real-time run; files under ``out``."""
    graph = Graph(
        GraphOptions(
            policy=policy,
            mode="realtime",
            record=str(out / "realtime.mcap"),
            log_dir=str(out / "logs_rt"),
        )
    )
    graph.start()
    try:
        graph.wait_ready()
        from et_interfaces.srv import ResetEpisode

        graph.call(graph.server_reset, ResetEpisode.Request(seed=EVAL_SEED_BASE, episode=0))
        graph.call(graph.sim_reset, ResetEpisode.Request(seed=EVAL_SEED_BASE, episode=0))
        graph.spin_for(2.0)
        before = {name: cpu_seconds(p.pid) for name, p in graph.processes.items()}
        start = time.perf_counter()
        graph.spin_for(seconds)
        elapsed = time.perf_counter() - start
        after = {name: cpu_seconds(p.pid) for name, p in graph.processes.items()}
    finally:
        graph.stop()
    return {name: 100.0 * (after[name] - before[name]) / elapsed for name in before}
