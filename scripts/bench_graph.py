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
from pathlib import Path

from et_graph.bench import lockstep_run, percentile, realtime_cpu

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "runs" / "bench_graph"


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
        r = lockstep_run(args.policy, args.episodes, rate, OUT)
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
        r = lockstep_run(args.policy, max(1, args.episodes - 1), 120.0, OUT, teams, 3)
        print(
            f"| {3 * teams} | {r['speed']:.1f} | {percentile(r['latency'], 50):.2f} / "
            f"{percentile(r['latency'], 99):.2f} |",
            flush=True,
        )
    cpu = realtime_cpu(args.policy, args.realtime_s, OUT)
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
