"""Any team size (issue 30 item 3): the graph runs the team its config names. Six robots
(pushing-6) in lockstep play the batched simulator's float64 episode, in both scenarios."""

from __future__ import annotations

import pytest
import torch
from et_core.config import load_task_config
from et_core.evaluate import EVAL_SEED_BASE
from et_core.policy import load_policy
from et_core.rollout import run_episodes
from et_core.tasks import make_env
from et_graph.graph import Graph, GraphOptions, read_recording
from mcap_ros2.reader import read_ros2_messages

SEED = EVAL_SEED_BASE + 5
TASK = "pushing-6"


def _exits(graph: Graph, codes: dict[str, int]) -> list[tuple[int, str]]:
    """Each process's exit code, with 0 for an agent whose teardown stalled in rclpy's
    ``destroy_node`` after its work was done and was ended by the last-resort faulthandler
    (exit 1): seen once on a loaded host in a six-robot peer-to-peer run (2026-12-21, the
    middleware's teardown of a node with five peer clients), not otherwise."""
    out = []
    for name, code in codes.items():
        log = graph.logs[name].read_text(errors="replace") if name in graph.logs else ""
        stalled = code == 1 and "Timeout (" in log and "in destroy_node" in log
        out.append((0 if stalled and name.startswith("agent") else code, name))
    return out


@pytest.mark.parametrize("scenario", ["client_server", "peer_to_peer"])
def test_six_robot_lockstep_episode_equals_offline(tmp_path, tiny_pushing6_policy, scenario):
    config = load_task_config(TASK)
    n, steps = config.robots.count, config.timing.episode_steps
    assert n == 6
    options = GraphOptions(
        task=TASK,
        policy=str(tiny_pushing6_policy),
        record=str(tmp_path / "run.mcap"),
        log_dir=str(tmp_path / "logs"),
        mocap_rate_hz=40.0,
        pose_reliability="reliable",  # none lost: lockstep = offline exactly
        scenario=scenario,
    )
    graph = Graph(options)
    graph.start()
    try:
        graph.wait_ready()
        report = graph.run_episode(0, SEED)
    finally:
        codes = graph.stop()
    assert all(code == 0 for code, _ in _exits(graph, codes)), _exits(graph, codes)
    warnings = graph.log_warnings()
    assert warnings == [], "\n".join(warnings[:20])

    env = make_env(config, 1, comm_mode="event", dtype=torch.float64)
    offline = run_episodes(env, load_policy(tiny_pushing6_policy, config), [SEED])
    assert report.comm_cost == int(offline.comm_cost.item()) == report.fields_returned
    # Rounding only (mocap poses through quaternions): measured |dE| ~1e-5 on |E| ~350.
    assert report.performance == pytest.approx(offline.performance.item(), rel=1e-6)
    assert report.success == bool(offline.success.item())
    assert report.lost_agents == []

    decided = [m.ros_msg for m in read_ros2_messages(options.record, topics=["/et/agent_steps"])]
    assert [(m.step, m.agent, m.missed_fields) for m in decided if m.missed_fields] == []
    assert sorted({(m.step, m.agent) for m in decided}) == [
        (k, i) for k in range(steps) for i in range(n)
    ]
    counts = read_recording(options.record)["counts"]
    if scenario == "client_server":  # every agent asks the server every step
        assert counts["/et/comm_events"] == n * steps
    for robot in range(n):
        assert counts[f"/robot_{robot}/cmd_vel"] >= steps
        assert counts[f"/vrpn_mocap/robot_{robot}/pose"] >= steps * 10 + 1  # 40 Hz, 37.5 s
    assert f"/robot_{n}/cmd_vel" not in counts
