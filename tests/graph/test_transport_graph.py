"""The paper's first task in the real graph (issue 30): transport's attached agents as nodes,
force commands on ``/<robot>/cmd_wrench``, lockstep episodes equal to the offline ones."""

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

SEEDS = [EVAL_SEED_BASE + 11, EVAL_SEED_BASE + 12]


def test_lockstep_transport_episodes_equal_the_offline_ones(tmp_path, tiny_transport_policy):
    config = load_task_config("transport")
    policy = load_policy(tiny_transport_policy, config)
    env = make_env(config, len(SEEDS), comm_mode=policy.comm_mode, dtype=torch.float64)
    offline = run_episodes(env, policy, SEEDS)
    graph = Graph(
        GraphOptions(
            task="transport",
            policy=str(tiny_transport_policy),
            record=str(tmp_path / "run.mcap"),
            log_dir=str(tmp_path / "logs"),
            mocap_rate_hz=40.0,
            pose_reliability="reliable",
        )
    )
    try:
        graph.start()
        graph.wait_ready()
        reports = [graph.run_episode(k, seed) for k, seed in enumerate(SEEDS)]
    finally:
        codes = graph.stop()
    assert all(code == 0 for code in codes.values()), codes
    for k, report in enumerate(reports):
        assert report.comm_cost == int(offline.comm_cost[k]) == report.fields_returned
        assert report.performance == pytest.approx(offline.performance[k].item(), abs=1e-6)
        assert report.success == bool(offline.success[k])
        assert report.lost_agents == []
    assert sum(r.comm_cost for r in reports) > 0  # the tiny policy asks: C is exercised
    counts = read_recording(tmp_path / "run.mcap")["counts"]
    steps = config.timing.episode_steps
    for robot in range(4):
        assert counts[f"/robot_{robot}/cmd_wrench"] >= 2 * steps
        assert counts[f"/robot_{robot}/applied_wrench"] >= 2 * steps
        assert f"/robot_{robot}/cmd_vel" not in counts
    forces = [
        m.ros_msg
        for m in read_ros2_messages(str(tmp_path / "run.mcap"), topics=["/robot_0/applied_wrench"])
    ]
    bound = config.agents.force_bound_n
    assert all(abs(f.wrench.force.x) <= bound and abs(f.wrench.force.y) <= bound for f in forces)
    assert any(f.wrench.force.x != 0.0 for f in forces)
