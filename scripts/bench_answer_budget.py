"""The agents' answer budget in the real-time graph: what a tighter or looser budget costs.

    python scripts/bench_answer_budget.py --episodes 5 --budgets-ms 50 100 150

In real time an agent waits at most ``request_budget_s`` from a broadcast's arrival for the
server's answer, then acts on what it holds (requested fields missing: -1; its own fields: the
last ones it got). For each budget this runs the same seeded episodes of the real-time graph
(no load besides the graph) and prints, read back from the recording: success, mean C, the
requested fields that missed the budget, the steps decided at the budget (every agent asks the
server every step, for its own fields at least), and the decision latency, broadcast to
command. The server's time to handle a request, from the recorded broadcast to its
``/et/comm_events`` record, shows whether the server or the round trip is slow.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np
from et_core.evaluate import EVAL_SEED_BASE
from et_core.names import BROADCAST, COMM_EVENTS, absolute
from et_graph.flood import requested_fields
from et_graph.graph import Graph, GraphOptions

ROOT = Path(__file__).resolve().parents[1]


def read_steps(record: Path) -> tuple[list[tuple[int, float, int]], list[float]]:
    """``[(requested fields, decision latency ms, missed fields)]`` per agent step, and the
    server's handling delay per request [ms] (comm event minus broadcast, log times)."""
    from mcap_ros2.reader import read_ros2_messages

    broadcast_ns: dict[tuple[int, int], int] = {}
    handled_ns: dict[tuple[int, int, int], int] = {}
    for item in read_ros2_messages(
        str(record), topics=[absolute(BROADCAST), absolute(COMM_EVENTS)]
    ):
        msg = item.ros_msg
        if item.channel.topic == absolute(BROADCAST):
            broadcast_ns.setdefault((msg.episode, msg.step), item.log_time_ns)
        else:
            handled_ns.setdefault((msg.episode, msg.step, msg.requester), item.log_time_ns)
    steps: dict[tuple[int, int, int], tuple[int, float, int]] = {}
    for msg, requested in requested_fields(record):
        steps.setdefault(
            (msg.episode, msg.step, msg.agent), (requested, msg.latency_ms, msg.missed_fields)
        )
    delays = [
        (t - broadcast_ns[key[:2]]) / 1e6
        for key, t in handled_ns.items()
        if key[:2] in broadcast_ns
    ]
    return [steps[key] for key in sorted(steps)], delays


def run(args: argparse.Namespace, budget_s: float, out: Path) -> list:
    """The episodes at one budget: their graph reports."""
    graph = Graph(
        GraphOptions(
            task=args.task,
            policy=args.policy,
            mode="realtime",
            request_budget_s=budget_s,
            record=str(out / "run.mcap"),
            log_dir=str(out),
        )
    )
    graph.start()
    try:
        graph.wait_ready()
        return [
            graph.run_episode(episode, args.seed_base + episode) for episode in range(args.episodes)
        ]
    finally:
        graph.stop()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=str(ROOT / "policies" / "pushing-event-dr"))
    parser.add_argument("--task", default="pushing-dr")
    parser.add_argument("--episodes", type=int, default=5, help="episodes per budget")
    parser.add_argument("--budgets-ms", type=float, nargs="+", default=[50.0, 100.0, 150.0])
    parser.add_argument("--seed-base", type=int, default=EVAL_SEED_BASE)
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_answer_budget")
    args = parser.parse_args()
    if args.episodes < 1 or any(not 0 < b < 250 for b in args.budgets_ms):
        parser.error("--episodes must be >= 1 and every budget in (0, 250) ms (the period)")
    print(
        f"real-time graph, {args.episodes} episodes per budget (seeds {args.seed_base}..), "
        f"task {args.task}, policy {args.policy}"
    )
    print()
    print(
        "| budget | success | mean C | requested fields missed | steps decided at the budget "
        "| decision latency p50 / p90 / max | server handled p50 / p90 / max |"
    )
    print("|---:|---:|---:|---:|---:|---|---|")
    for budget_ms in args.budgets_ms:
        out = args.out / f"budget_{budget_ms:.0f}ms"
        reports = run(args, budget_ms / 1e3, out)
        rows, delays = read_steps(out / "run.mcap")
        steps = np.array(rows, dtype=float)
        requested, latency, missed = steps[:, 0], steps[:, 1], steps[:, 2]
        at_budget = int((latency >= budget_ms - 1.0).sum())
        p = np.percentile(latency, [50, 90, 100])
        h = np.percentile(delays, [50, 90, 100]) if delays else [float("nan")] * 3
        successes = sum(r.success for r in reports)
        mean_c = statistics.fmean(r.comm_cost for r in reports)
        print(
            f"| {budget_ms:.0f} ms | {successes}/{len(reports)} | {mean_c:.1f} "
            f"| {int(missed.sum())}/{int(requested.sum())} "
            f"({100 * missed.sum() / max(requested.sum(), 1):.1f}%) "
            f"| {at_budget}/{len(steps)} ({100 * at_budget / len(steps):.1f}%) "
            f"| {p[0]:.0f} / {p[1]:.0f} / {p[2]:.0f} ms | {h[0]:.0f} / {h[1]:.0f} / {h[2]:.0f} ms |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
