"""Parity of the ROS graph (lockstep) with the batched simulator's offline evaluation
(``scripts/graph_parity.py`` prints it; ``tests/graph/test_parity.py`` asserts it)."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from et_core.config import load_task_config
from et_core.evaluate import EVAL_SEED_BASE
from et_core.policy import load_policy
from et_core.rollout import run_episodes
from et_core.tasks import graph_setting, make_env

from et_graph.graph import Graph, GraphOptions


@dataclass
class Parity:
    """The same seeded episodes through the graph and offline (float64 and float32)."""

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
    same_success_share: float
    """Share of episodes that succeed (or fail) as offline (float64)."""
    offline32_success: float
    offline32_mean_e: float
    scenario: str = "client_server"
    graph_e: list[float] = field(default_factory=list)
    """Per episode, the graph's E (seed order)."""
    graph_c: list[int] = field(default_factory=list)
    offline_e: list[float] = field(default_factory=list)
    """Per episode, the float64 offline E."""
    offline_c: list[int] = field(default_factory=list)
    missed_steps: int = 0
    """Agent steps with a missed field (lost or late answers) over every episode."""


def measure(
    policy_dir: str,
    episodes: int,
    mocap_rate: float = 40.0,
    seed_base: int = EVAL_SEED_BASE,
    log_dir: str = "runs/parity/logs",
    robot_env_script: str | None = None,
    task: str = "pushing",
    scenario: str = "client_server",
    pose_reliability: str | None = None,
) -> Parity:
    """Run ``episodes`` seeded episodes of ``policy_dir`` on ``task`` through the lockstep graph
    and the batched simulator; ``robot_env_script`` runs the robot side in that environment;
    ``scenario``: the graph's (``GraphOptions.scenario``); ``pose_reliability``: the mocap QoS
    (None: ``GraphOptions``' default).
    Offline, the task runs the setting the graph simulates (:func:`et_core.tasks.graph_setting`:
    pushing-dr, what its world draws from the seeds)."""
    seeds = [seed_base + k for k in range(episodes)]
    config = graph_setting(load_task_config(task))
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
            task=task,
            mocap_rate_hz=mocap_rate,
            log_dir=log_dir,
            robot_env_script=robot_env_script,
            scenario=scenario,
            **({} if pose_reliability is None else {"pose_reliability": pose_reliability}),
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
        same_success_share=(torch.tensor([r.success for r in reports]) == offline.success.cpu())
        .double()
        .mean()
        .item(),
        offline32_success=offline32.success.float().mean().item(),
        offline32_mean_e=offline32.performance.double().mean().item(),
        scenario=scenario,
        graph_e=e_graph.tolist(),
        graph_c=c_graph.tolist(),
        offline_e=offline.performance.double().tolist(),
        offline_c=offline.comm_cost.tolist(),
    )
