"""Benchmark the ROS 2 graph: lockstep speed, control latency, CPU per node at real time.

    python scripts/bench_graph.py --policy policies/pushing-event --episodes 3

Prints markdown tables:
- lockstep: simulated seconds per wall second (multiple of real time), median over episodes;
- control latency, snapshot to command: per step, the wall time from the server's broadcast of
  step k reaching this node to every agent's AgentStep for step k reaching it (p50 / p99), and
  the agents' own broadcast-to-command times (AgentStep.latency_ms);
- CPU per node: utime + stime from /proc over a real-time window, as % of one core.
Scaling: 3, 6 and 12 robots as 1, 2 and 4 teams of three (each with its own payload and server)
in one world, three agent nodes per process.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np
from et_core.evaluate import EVAL_SEED_BASE
from et_graph.graph import Graph, GraphOptions

ROOT = Path(__file__).resolve().parent.parent


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q)) if values else float("nan")


def lockstep_run(
    policy: str, episodes: int, mocap_rate: float, teams: int = 1, agents_per_process: int = 1
) -> dict:
    from et_interfaces.msg import AgentStep, PayloadBroadcast
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    graph = Graph(
        GraphOptions(
            policy=policy,
            mocap_rate_hz=mocap_rate,
            log_dir=str(ROOT / "runs" / "bench_graph" / f"logs_{teams}"),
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
        graph.node.create_subscription(PayloadBroadcast, f"{ns}/et/broadcast", on_broadcast, qos)
        graph.node.create_subscription(AgentStep, f"{ns}/et/agent_steps", on_step, qos)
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


def realtime_cpu(policy: str, seconds: float) -> dict[str, float]:
    graph = Graph(
        GraphOptions(
            policy=policy,
            mode="realtime",
            record=str(ROOT / "runs" / "bench_graph" / "realtime.mcap"),
            log_dir=str(ROOT / "runs" / "bench_graph" / "logs_rt"),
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=str(ROOT / "policies" / "pushing-event"))
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--realtime-s", type=float, default=15.0)
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores; policy {args.policy}")
    print()
    print(
        "| mocap rate | lockstep speed (x real time) | snapshot->all commands p50 / p99 [ms] "
        "| agent broadcast->command p50 / p99 [ms] |"
    )
    print("|---:|---:|---:|---:|")
    for rate in (120.0, 40.0):
        r = lockstep_run(args.policy, args.episodes, rate)
        print(
            f"| {rate:.0f} Hz | {r['speed']:.1f} | {percentile(r['latency'], 50):.2f} / "
            f"{percentile(r['latency'], 99):.2f} | {percentile(r['agent'], 50):.2f} / "
            f"{percentile(r['agent'], 99):.2f} |",
            flush=True,
        )
    print()
    print(
        "Scaling (120 Hz mocap, teams of 3 robots with their own payload and server, "
        "3 agent nodes per process):"
    )
    print()
    print("| robots | lockstep speed (x real time) | snapshot->all commands p50 / p99 [ms] |")
    print("|---:|---:|---:|")
    for teams in (1, 2, 4):
        r = lockstep_run(args.policy, max(1, args.episodes - 1), 120.0, teams, 3)
        print(
            f"| {3 * teams} | {r['speed']:.1f} | {percentile(r['latency'], 50):.2f} / "
            f"{percentile(r['latency'], 99):.2f} |",
            flush=True,
        )
    cpu = realtime_cpu(args.policy, args.realtime_s)
    print()
    print(f"CPU per node at real time (120 Hz mocap, {args.realtime_s:.0f} s window, recorder on):")
    print()
    print("| node | CPU [% of one core] |")
    print("|---|---:|")
    for name, value in sorted(cpu.items()):
        print(f"| {name} | {value:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
