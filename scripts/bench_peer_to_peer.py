"""Client-server beside peer-to-peer (issue 30): traffic, answer latency, a dead process.

    python scripts/bench_peer_to_peer.py traffic --task pushing-dr \\
        --policy policies/pushing-event-dr --mode realtime --episodes 3
    python scripts/bench_peer_to_peer.py kill --task pushing-dr \\
        --policy policies/pushing-event-dr --scenario peer_to_peer --episodes 20
    python scripts/bench_peer_to_peer.py compare runs/p2p/a.json runs/p2p/b.json
    python scripts/bench_peer_to_peer.py read --task pushing-dr \
        runs/cs/run.mcap runs/p2p/run.mcap   # the traffic tables of two run_graph.py recordings

``traffic`` runs the same seeded episodes in both scenarios with the recorder on and prints,
per control step, the messages and CDR bytes on every topic (read back from the MCAP) and on
the field services (one request and one answer per ``/et/comm_events`` record that crossed the
network; a peer's self-request does not), then the answer latency: recorded broadcast to the
recorded answer event (the server's or the peer's handling time, log times) and the agents'
broadcast-to-command latency at the steps they asked another agent for fields.

``kill`` runs each episode in a graph of its own and SIGKILLs one agent's process at
``--at-step`` (agent ``k mod N`` in episode k): success, lost robots, any other node's crash.

``compare`` reads two ``graph_parity.py --json`` files of the same seeds: the share of episodes
with the same C, the largest per-episode |dE| between the two graphs, and each against offline.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    if not ordered:
        return float("nan")
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def topic_group(topic: str) -> str:
    """Topics grouped as a table row (the robots' and bodies' topics together)."""
    parts = topic.strip("/").split("/")
    if parts[0] == "vrpn_mocap":
        return "/vrpn_mocap/<body>/pose"
    if parts[0].startswith("robot_"):
        return f"/<robot>/{'/'.join(parts[1:])}"
    if parts[:2] == ["et", "peer_cost"]:
        return "/et/peer_cost/<robot>"
    return topic


def service_bytes(scenario: str, event, n: int, layout) -> tuple[int, int]:
    """CDR bytes of the request and the answer an event stands for (0, 0: no network hop)."""
    from et_interfaces.srv import PeerFields, RequestFields
    from rclpy.serialization import serialize_message

    d, num_fields = layout.num_dims, layout.num_fields
    if scenario == "peer_to_peer":
        peer = list(event.agent_mask).index(True)
        if peer == event.requester:
            return 0, 0  # a self-request: the agent's own snapshot
        request = PeerFields.Request(
            requester=event.requester,
            episode=event.episode,
            step=event.step,
            field_mask=list(event.field_mask),
        )
        response = PeerFields.Response(
            accepted=event.accepted, error=event.error, step=event.step,
            values=[0.0] * d, received=[False] * num_fields,
        )  # fmt: skip
    else:
        request = RequestFields.Request(
            requester=event.requester,
            step=event.step,
            agent_mask=list(event.agent_mask),
            field_mask=list(event.field_mask),
        )
        response = RequestFields.Response(
            accepted=event.accepted, error=event.error, step=event.step,
            values=[0.0] * (n * d), received=[False] * (n * num_fields), own_values=[0.0] * d,
        )  # fmt: skip
    return len(serialize_message(request)), len(serialize_message(response))


def read_traffic(record: Path, scenario: str, config) -> dict:
    """Per-step messages/bytes per topic group and service, and the latencies, of a recording."""
    from et_core.tasks import make_snapshot_builder
    from mcap.reader import make_reader
    from mcap_ros2.reader import read_ros2_messages

    n = config.num_agents
    layout = make_snapshot_builder(config).layout
    counts: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    with open(record, "rb") as stream:
        reader = make_reader(stream)
        for _schema, channel, message in reader.iter_messages():
            row = counts[topic_group(channel.topic)]
            row[0] += 1
            row[1] += len(message.data)
    ticks: set[tuple[int, int]] = set()
    broadcast_ns: dict[tuple[int, int], int] = {}
    served_ns: list[tuple[tuple[int, int], int]] = []
    service = counts["field service (request + answer)"]
    previous: dict[tuple[int, int], tuple] = {}
    decision_ms: list[float] = []
    topics = ["/et/tick", "/et/broadcast", "/et/comm_events", "/et/agent_steps"]
    for item in read_ros2_messages(str(record), topics=topics):
        msg, topic = item.ros_msg, item.channel.topic
        if topic == "/et/tick":
            if not msg.done:
                ticks.add((msg.episode, msg.step))
        elif topic == "/et/broadcast":
            broadcast_ns.setdefault((msg.episode, msg.step), item.log_time_ns)
        elif topic == "/et/comm_events":
            sent, answered = service_bytes(scenario, msg, n, layout)
            if sent:
                service[0] += 2
                service[1] += sent + answered
                served_ns.append(((msg.episode, msg.step), item.log_time_ns))
        else:
            chosen = previous.get((msg.episode, msg.agent))
            previous[(msg.episode, msg.agent)] = (tuple(msg.comm_agents), tuple(msg.comm_fields))
            if chosen is not None and msg.step > 0:
                agents, fields = chosen
                asked_other = any(c > 0 for j, c in enumerate(agents) if j != msg.agent)
                if asked_other and any(f > 0 for f in fields):
                    decision_ms.append(msg.latency_ms)
    steps = max(len(ticks), 1)
    serve_ms = [(t - broadcast_ns[k]) / 1e6 for k, t in served_ns if k in broadcast_ns]
    return {
        "steps": steps,
        "per_step": {g: (c / steps, b / steps) for g, (c, b) in sorted(counts.items())},
        "serve_ms": serve_ms,
        "decision_ms": decision_ms,
    }


def run_graph(args, scenario: str, out: Path, kill_at=None, seeds=None) -> list:
    from et_graph.graph import Graph, GraphOptions

    options = GraphOptions(
        task=args.task,
        policy=args.policy,
        mode=args.mode,
        mocap_rate_hz=args.mocap_rate,
        scenario=scenario,
        log_dir=str(out / "logs"),
        record=str(out / "run.mcap") if args.record else None,
        pose_reliability=args.pose_reliability,
    )
    graph = Graph(options)
    reports = []
    try:
        graph.start()
        graph.wait_ready()
        for k, seed in enumerate(seeds):
            reports.append(graph.run_episode(k, seed, kill_at=kill_at))
    finally:
        codes = graph.stop()
    return reports, codes, graph


def traffic(args) -> int:
    from et_core.config import load_task_config

    config = load_task_config(args.task)
    seeds = [args.seed_base + k for k in range(args.episodes)]
    results = {}
    for scenario in ("client_server", "peer_to_peer"):
        out = Path(args.out) / f"traffic_{args.mode}_{scenario}"
        args.record = True
        reports, codes, _ = run_graph(args, scenario, out, seeds=seeds)
        t = read_traffic(out / "run.mcap", scenario, config)
        t["success"] = sum(r.success for r in reports) / len(reports)
        t["mean_c"] = statistics.mean(r.comm_cost for r in reports)
        results[scenario] = t
        print(f"{scenario}: success {t['success']:.2f}, mean C {t['mean_c']:.1f}, exit codes "
              f"{codes}", flush=True)  # fmt: skip
    print_tables(results, f"{args.mode}, {args.mocap_rate:.0f} Hz mocap, {args.episodes} episodes")
    Path(args.out, f"traffic_{args.mode}.json").write_text(json.dumps(results))
    return 0


def read(args) -> int:
    from et_core.config import load_task_config

    config = load_task_config(args.task)
    results = {
        "client_server": read_traffic(Path(args.client_server), "client_server", config),
        "peer_to_peer": read_traffic(Path(args.peer_to_peer), "peer_to_peer", config),
    }
    print_tables(results, "recorded runs")
    return 0


def print_tables(results: dict, what: str) -> None:
    groups = sorted(set().union(*(r["per_step"] for r in results.values())))
    print(f"\n| per control step ({what}) | client-server msgs | bytes | peer-to-peer msgs "
          "| bytes |")  # fmt: skip
    print("|---|---:|---:|---:|---:|")
    for g in groups:
        cells = []
        for scenario in ("client_server", "peer_to_peer"):
            c, b = results[scenario]["per_step"].get(g, (0.0, 0.0))
            cells += [f"{c:.2f}", f"{b:.0f}"]
        print(f"| `{g}` | " + " | ".join(cells) + " |")
    for scenario, r in results.items():
        s, d = r["serve_ms"], r["decision_ms"]
        print(
            f"{scenario}: broadcast -> answer handled p50 {percentile(s, 0.5):.2f} / p99 "
            f"{percentile(s, 0.99):.2f} ms ({len(s)} answers); broadcast -> command at steps "
            f"asking another agent p50 {percentile(d, 0.5):.2f} / p99 {percentile(d, 0.99):.2f}"
            f" ms ({len(d)} agent steps)"
        )


def kill(args) -> int:
    from et_core.config import load_task_config

    n = load_task_config(args.task).num_agents
    rows = []
    for k in range(args.episodes):
        seed = args.seed_base + k
        victim = f"agent_{k % n}"
        out = Path(args.out) / f"kill_{args.scenario}" / f"episode_{k}"
        args.record = False
        reports, codes, graph = run_graph(
            args, args.scenario, out, kill_at=(victim, args.at_step), seeds=[seed]
        )
        report = reports[0]
        crashed = {name: c for name, c in codes.items() if name != victim and c not in (0, None)}
        missed = sum(1 for line in graph.log_warnings() if "no answer from" in line)
        rows.append(
            {
                "seed": seed,
                "killed": victim,
                "success": report.success,
                "performance": report.performance,
                "comm_cost": report.comm_cost,
                "lost_agents": report.lost_agents,
                "other_crashes": crashed,
                "budget_warnings": missed,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    Path(args.out, f"kill_{args.scenario}.json").write_text(json.dumps(rows, indent=1))
    ok = sum(r["success"] for r in rows)
    crashes = sum(bool(r["other_crashes"]) for r in rows)
    print(f"{args.scenario}: {ok} of {len(rows)} episodes succeeded with one agent killed at "
          f"step {args.at_step}; episodes where another node crashed: {crashes}")  # fmt: skip
    return 0


def compare(args) -> int:
    a, b = (json.loads(Path(p).read_text()) for p in (args.a, args.b))
    same_c = [x == y for x, y in zip(a["graph_c"], b["graph_c"])]
    de = [abs(x - y) for x, y in zip(a["graph_e"], b["graph_e"])]
    print(f"{a['scenario']} vs {b['scenario']} graph on {len(same_c)} episodes: same C in "
          f"{sum(same_c)}, max |dE| {max(de):.2e}, |dE| <= 1e-9 in {sum(d <= 1e-9 for d in de)}")  # fmt: skip
    for run in (a, b):
        same = sum(x == y for x, y in zip(run["graph_c"], run["offline_c"]))
        de = [abs(x - y) for x, y in zip(run["graph_e"], run["offline_e"])]
        close = sum(d <= 1e-6 for d in de)
        print(f"{run['scenario']} vs offline float64: same C in {same}, |dE| <= 1e-6 in {close} "
              f"(both: {sum(x == y and d <= 1e-6 for x, y, d in zip(run['graph_c'], run['offline_c'], de))}), "
              f"max |dE| {max(de):.2e}; success {run['graph_success']:.2f} vs "
              f"{run['offline_success']:.2f}")  # fmt: skip
    return 0


def main(argv: list[str] | None = None) -> int:
    from et_core.evaluate import EVAL_SEED_BASE

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("traffic", "kill"):
        p = sub.add_parser(name)
        p.add_argument("--task", default="pushing-dr")
        p.add_argument("--policy", default=str(ROOT / "policies" / "pushing-event-dr"))
        p.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"))
        p.add_argument("--episodes", type=int, default=3 if name == "traffic" else 20)
        p.add_argument("--seed-base", type=int, default=EVAL_SEED_BASE)
        p.add_argument("--mocap-rate", type=float, default=120.0)
        p.add_argument("--pose-reliability", default="best_effort")
        p.add_argument("--out", default=str(ROOT / "runs" / "p2p"))
        if name == "kill":
            p.add_argument("--scenario", default="peer_to_peer")
            p.add_argument("--at-step", type=int, default=75)
    p = sub.add_parser("read")
    p.add_argument("--task", default="pushing-dr")
    p.add_argument("client_server", help="a client-server run's run.mcap")
    p.add_argument("peer_to_peer", help="a peer-to-peer run's run.mcap")
    p = sub.add_parser("compare")
    p.add_argument("a")
    p.add_argument("b")
    args = parser.parse_args(argv)
    commands = {"traffic": traffic, "kill": kill, "compare": compare, "read": read}
    return commands[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
