"""Parity of the ROS graph (lockstep) with the batched simulator's offline evaluation.

    python scripts/graph_parity.py --policy policies/pushing-event --episodes 50
    python scripts/graph_parity.py --robot-profile   # agents, server, recorder on Python 3.12

Runs the same seeded episodes through the graph and through ``et_core.evaluate``'s batched
simulator and prints success rates, mean E and C, the largest per-episode |dE|, and whether the
cost the server charged equals the fields it returned in every episode.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import torch
from et_core.config import load_task_config
from et_core.evaluate import EVAL_SEED_BASE
from et_core.policy import load_policy
from et_core.rollout import run_episodes
from et_core.tasks import make_env
from et_graph.graph import Graph, GraphOptions

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Parity:
    episodes: int
    graph_success: float
    offline_success: float
    graph_mean_e: float
    offline_mean_e: float
    max_abs_e_diff: float
    graph_mean_c: float
    offline_mean_c: float
    cost_equals_fields_returned: bool
    same_cost_share: float
    """Share of episodes with exactly the offline (float64) C."""
    offline32_success: float
    offline32_mean_e: float


def measure(
    policy_dir: str,
    episodes: int,
    mocap_rate: float = 40.0,
    seed_base: int = EVAL_SEED_BASE,
    log_dir: str | None = None,
    robot_env_script: str | None = None,
) -> Parity:
    seeds = [seed_base + k for k in range(episodes)]
    config = load_task_config("pushing")
    policy = load_policy(policy_dir, config)
    # The graph integrates in float64 (pymunk) and a loaded policy acts in float64: so does
    # et_core.evaluate. The float32 simulator (what training runs) is reported beside it: the
    # thresholds c, d > 0 make event-triggered episodes sensitive to rounding.
    offline = run_episodes(
        make_env(config, episodes, comm_mode=policy.comm_mode, dtype=torch.float64), policy, seeds
    )
    offline32 = run_episodes(make_env(config, episodes, comm_mode=policy.comm_mode), policy, seeds)
    graph = Graph(
        GraphOptions(
            policy=policy_dir,
            mocap_rate_hz=mocap_rate,
            log_dir=log_dir or str(ROOT / "runs" / "parity" / "logs"),
            robot_env_script=robot_env_script,
        )
    )
    reports = []
    try:
        graph.start()
        graph.wait_ready()
        for k, seed in enumerate(seeds):
            reports.append(graph.run_episode(k, seed))
    finally:
        graph.stop()
    e_graph = torch.tensor([r.performance for r in reports])
    c_graph = torch.tensor([r.comm_cost for r in reports])
    return Parity(
        episodes=episodes,
        graph_success=sum(r.success for r in reports) / episodes,
        offline_success=offline.success.float().mean().item(),
        graph_mean_e=e_graph.mean().item(),
        offline_mean_e=offline.performance.double().mean().item(),
        max_abs_e_diff=(e_graph - offline.performance.double()).abs().max().item(),
        graph_mean_c=c_graph.double().mean().item(),
        offline_mean_c=offline.comm_cost.double().mean().item(),
        cost_equals_fields_returned=all(r.comm_cost == r.fields_returned for r in reports),
        same_cost_share=(c_graph == offline.comm_cost).double().mean().item(),
        offline32_success=offline32.success.float().mean().item(),
        offline32_mean_e=offline32.performance.double().mean().item(),
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=str(ROOT / "policies" / "pushing-event"))
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--mocap-rate", type=float, default=40.0)
    parser.add_argument(
        "--robot-profile",
        action="store_true",
        help="run the robot side (agents, server) from the Python 3.12 robot profile "
        "(bash scripts/bootstrap_robot.sh), the exported numpy policy, no torch",
    )
    args = parser.parse_args()
    script = str(ROOT / "scripts" / "robot_env.sh") if args.robot_profile else None
    p = measure(args.policy, args.episodes, args.mocap_rate, robot_env_script=script)
    where = "robot side on 3.12, numpy runtime" if args.robot_profile else "all on 3.11"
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
        f"{100 * p.same_cost_share:.0f}% of episodes; server cost == fields returned: "
        f"{p.cost_equals_fields_returned}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
