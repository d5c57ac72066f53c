"""Parity of the ROS graph (lockstep) with the batched simulator's offline evaluation.

    python scripts/graph_parity.py --policy policies/pushing-event --episodes 50
    python scripts/graph_parity.py --robot-profile   # agents, server, recorder on Python 3.12
    python scripts/graph_parity.py --task pushing-dr --policy policies/pushing-event-dr
    python scripts/graph_parity.py --task transport --policy policies/transport-high
    python scripts/graph_parity.py --task pushing-6 --policy policies/pushing-event-6
    python scripts/graph_parity.py --scenario peer_to_peer   # no server on the field path

Runs the same seeded episodes through the graph and through ``et_core.evaluate``'s batched
simulator and prints success rates, mean E and C, the largest per-episode |dE|, and whether the
cost the server charged equals the fields it returned in every episode (``et_graph.parity``).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

from et_agent.contract import SCENARIOS
from et_core.config import SHIPPED_CONFIGS
from et_graph.parity import measure

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=str(ROOT / "policies" / "pushing-event"))
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument(
        "--task",
        default="pushing",
        help=f"a task config (a shipped name: {', '.join(sorted(SHIPPED_CONFIGS))}; or a YAML "
        "path); offline it runs the setting the graph simulates (pushing-dr: its world "
        "randomization only, as the graph draws)",
    )
    parser.add_argument("--mocap-rate", type=float, default=40.0)
    parser.add_argument(
        "--robot-profile",
        action="store_true",
        help="run the robot side (agents, server) from the Python 3.12 robot profile "
        "(bash scripts/bootstrap_robot.sh), the exported numpy policy, no torch",
    )
    parser.add_argument(
        "--scenario",
        default="client_server",
        choices=SCENARIOS,
        help="the graph's scenario (docs/graph.md): the server serves the fields, or each "
        "agent serves its own robot's",
    )
    parser.add_argument(
        "--pose-reliability",
        default=None,
        choices=("best_effort", "reliable"),
        help="mocap QoS (default: the graph's, best_effort); reliable loses no sample",
    )
    parser.add_argument(
        "--log-dir",
        default=str(ROOT / "runs" / "parity" / "logs"),
        help="the nodes' logs and the server's state file (one per run running side by side)",
    )
    parser.add_argument("--json", default=None, help="also write the per-episode numbers here")
    args = parser.parse_args()
    script = str(ROOT / "scripts" / "robot_env.sh") if args.robot_profile else None
    p = measure(
        args.policy,
        args.episodes,
        args.mocap_rate,
        log_dir=args.log_dir,
        robot_env_script=script,
        task=args.task,
        scenario=args.scenario,
        pose_reliability=args.pose_reliability,
    )
    if args.json:
        Path(args.json).write_text(json.dumps(asdict(p), indent=1))
    where = "robot side on 3.12, numpy runtime" if args.robot_profile else "all on 3.11"
    where += f", {args.scenario}"
    print(
        f"| {p.episodes} episodes | graph (lockstep, {args.mocap_rate:.0f} Hz mocap, {where}) "
        "| batched sim, float64 (et_core.evaluate) | batched sim, float32 (training) |"
    )
    print("|---|---:|---:|---:|")
    print(
        f"| success | {p.graph_success:.2f} | {p.offline_success:.2f} | {p.offline32_success:.2f} |"
    )
    print(f"| mean E | {p.graph_mean_e:.3f} | {p.offline_mean_e:.3f} | {p.offline32_mean_e:.3f} |")
    print(f"| mean C | {p.graph_mean_c:.1f} | {p.offline_mean_c:.1f} | - |")
    print(
        f"\nvs float64: max per-episode |dE| {p.max_abs_e_diff:.2e}, same C in "
        f"{100 * p.same_cost_share:.0f}% and the same success in "
        f"{100 * p.same_success_share:.0f}% of episodes; server cost == fields returned: "
        f"{p.cost_equals_fields_returned}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
