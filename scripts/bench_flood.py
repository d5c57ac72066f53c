"""Missed answers under a rogue request flood, in the lockstep or the real-time graph.

    python scripts/bench_flood.py --mode realtime --episodes 2
    python scripts/bench_flood.py --mode lockstep --rate-hz 500

For each condition (no flood; a rogue process sending bad requests at ``--rate-hz`` to agent
0's service for ``--flood-s`` seconds from step 10 of every episode, loopback only), runs the
graph with the shipped policy and prints, per agent, the requests (steps that asked for fields) whose answer
missed the budget and the share of requested fields missed, read back from the recording.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from et_core.evaluate import EVAL_SEED_BASE
from et_core.names import request_service
from et_graph.flood import missed_answers
from et_graph.graph import Graph, GraphOptions

ROOT = Path(__file__).resolve().parents[1]


def run(args, flood_hz: float, out: Path) -> tuple[list, int, int, float]:
    """The episodes of one condition; (misses per agent, successes, rogue requests sent, the
    rogue's achieved rate [requests/s])."""
    graph = Graph(
        GraphOptions(
            policy=args.policy, mode=args.mode, record=str(out / "run.mcap"), log_dir=str(out)
        )
    )
    graph.start()
    successes, rogue_sent, sending_s = 0, 0, 0.0
    try:
        graph.wait_ready()
        for episode in range(args.episodes):
            rogue = f"rogue_{episode}"

            def start_flood(step: int, rogue: str = rogue) -> None:
                if flood_hz and step >= 10 and rogue not in graph.processes:
                    nice = ["nice", "-n", str(args.rogue_nice)] if args.rogue_nice else []
                    graph.start_process(rogue, [*nice, sys.executable, "-m", "et_graph.flood",
                        "--service", request_service("robot_0"), "--rate-hz", str(flood_hz),
                        "--seconds", str(args.flood_s)])  # fmt: skip

            report = graph.run_episode(episode, EVAL_SEED_BASE + episode, on_step=start_flood)
            successes += report.success
            if flood_hz:
                graph.processes[rogue].wait(timeout=args.flood_s + 30)
                counts = json.loads(graph.logs[rogue].read_text().strip().splitlines()[-1])
                rogue_sent += counts["sent"]
                sending_s += counts["sending_s"]
                print(f"episode {episode}: rogue {counts}", file=sys.stderr)
    finally:
        graph.stop()
    rate = rogue_sent / sending_s if sending_s else 0.0
    return missed_answers(out / "run.mcap", num_agents=3), successes, rogue_sent, rate


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=str(ROOT / "policies" / "pushing-event"))
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="realtime")
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--rate-hz", type=float, default=500.0)
    parser.add_argument("--flood-s", type=float, default=30.0, help="flood duration per episode")
    parser.add_argument(
        "--rogue-nice",
        type=int,
        default=0,
        help="the rogue's CPU priority (nice 0..19): on robots a rogue runs on another host, "
        "not on the graph's CPU; a positive nice approximates that on one machine (the rate "
        "it still achieves is printed)",
    )
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_flood")
    args = parser.parse_args()
    if not 0 <= args.rogue_nice <= 19:
        parser.error(f"--rogue-nice {args.rogue_nice}: a nice value is 0..19")
    print(f"{args.mode} graph, {args.episodes} episodes per condition, policy {args.policy}, "
          f"rogue at nice {args.rogue_nice}")  # fmt: skip
    print()
    print("| flood on agent 0's service | rogue requests (achieved rate) | success | agent "
          "| requests | missed | fields missed |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|")
    for flood_hz in (0.0, args.rate_hz):
        misses, successes, sent, rate = run(args, flood_hz, args.out / f"flood_{flood_hz:.0f}")
        for agent, m in enumerate(misses):
            share = m.missed_fields / m.fields if m.fields else 0.0
            print(
                f"| {f'{flood_hz:.0f} /s' if flood_hz else 'none'} | {sent:,} ({rate:.0f}/s) "
                f"| {successes}/{args.episodes} | {agent} | {m.requests} | {m.missed_requests} "
                f"| {m.missed_fields}/{m.fields} ({100 * share:.1f}%) |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
