"""The peer-to-peer scenario through the real graph (issue 30): no server on the field path,
each agent serves its own robot's fields; lockstep = the client-server graph = offline, and a
killed peer costs only its own robot's fields."""

from __future__ import annotations

import pytest
import torch
from et_core.config import load_task_config
from et_core.evaluate import EVAL_SEED_BASE
from et_core.policy import load_policy
from et_core.rollout import run_episodes
from et_core.tasks import make_env
from et_graph.graph import Graph, GraphOptions
from mcap_ros2.reader import read_ros2_messages

SEED = EVAL_SEED_BASE + 5


def _run(tmp_path, policy, scenario: str, kill_at=None, **options):
    graph = Graph(
        GraphOptions(
            policy=str(policy),
            record=str(tmp_path / f"{scenario}.mcap"),
            log_dir=str(tmp_path / f"{scenario}_logs"),
            mocap_rate_hz=40.0,
            scenario=scenario,
            **options,
        )
    )
    try:
        graph.start()
        graph.wait_ready()
        report = graph.run_episode(0, SEED, kill_at=kill_at)
    finally:
        codes = graph.stop()
    return graph, report, codes


def _messages(path, topic):
    return [m.ros_msg for m in read_ros2_messages(str(path), topics=[topic])]


def test_a_lockstep_peer_to_peer_episode_is_the_client_server_and_the_offline_one(
    tmp_path, tiny_pushing_policy
):
    config = load_task_config("pushing")
    env = make_env(config, 1, comm_mode="event", dtype=torch.float64)
    offline = run_episodes(env, load_policy(tiny_pushing_policy, config), [SEED])
    results = {}
    for scenario in ("client_server", "peer_to_peer"):
        graph, report, codes = _run(
            tmp_path, tiny_pushing_policy, scenario, pose_reliability="reliable"
        )
        assert all(code == 0 for code in codes.values()), (scenario, codes)
        warnings = graph.log_warnings()
        assert warnings == [], "\n".join(warnings[:20])
        steps = _messages(graph.options.record, "/et/agent_steps")
        assert [(m.step, m.agent) for m in steps if m.missed_fields] == [], scenario
        assert report.comm_cost == report.fields_returned  # charged == returned
        results[scenario] = (report, steps, graph)
    cs, p2p = results["client_server"][0], results["peer_to_peer"][0]
    print(f"E offline {offline.performance.item():.9f} cs {cs.performance:.9f} p2p "
          f"{p2p.performance:.9f}; C {int(offline.comm_cost.item())} {cs.comm_cost} "
          f"{p2p.comm_cost}")  # fmt: skip
    # The same formulas on the same samples: the client-server graph's episode, bit for bit.
    assert p2p.comm_cost == cs.comm_cost
    assert p2p.performance == pytest.approx(cs.performance, abs=1e-9)
    assert p2p.success == cs.success
    decisions = {
        s: {(m.step, m.agent): (tuple(m.control), tuple(m.comm_agents)) for m in steps}
        for s, (_, steps, _) in results.items()
    }
    assert decisions["peer_to_peer"] == decisions["client_server"]
    # And the offline episode (float64).
    assert p2p.comm_cost == int(offline.comm_cost.item())
    assert p2p.performance == pytest.approx(offline.performance.item(), abs=1e-6)
    # No field passed through the server: every answer came from the robot's own peer.
    events = _messages(results["peer_to_peer"][2].options.record, "/et/comm_events")
    assert events and all(e.accepted and sum(e.agent_mask) == 1 for e in events)
    assert sum(e.fields_returned for e in events) == p2p.comm_cost


def test_a_killed_peer_yields_minus_one_answers_and_no_crash(tmp_path, tiny_pushing_policy):
    """SIGKILL agent 0 mid-episode (the tiny policy's agents 1 and 2 ask it for its fields
    at almost every step): the episode is reported, no other node crashes, robot 0 is lost,
    and the others' requests to agent 0 come back -1 (missed)."""
    kill_step, dead, alive = 40, 0, (1, 2)
    graph, report, codes = _run(
        tmp_path, tiny_pushing_policy, "peer_to_peer", kill_at=(f"agent_{dead}", kill_step),
        request_budget_s=0.3,
    )  # fmt: skip
    assert report.lost_agents == [dead]
    assert codes[f"agent_{dead}"] != 0
    assert all(code == 0 for name, code in codes.items() if name != f"agent_{dead}"), codes
    steps = _messages(graph.options.record, "/et/agent_steps")
    survivors = {(m.step, m.agent): m for m in steps if m.agent != dead}
    assert set(survivors) == {(k, i) for k in range(150) for i in alive}
    events = _messages(graph.options.record, "/et/comm_events")
    served = {(e.step, e.requester, e.agent_mask.index(True)) for e in events if e.accepted}
    later = range(kill_step + 2, 150)
    # Nothing was served by the dead peer after the kill.
    assert not [k for k in served if k[2] == dead and k[0] in later]
    # Each request to it (chosen at step k - 1: c_i0 > 0) came back -1: missed.
    asked = 0
    for k in later:
        for i in alive:
            chosen = survivors[(k - 1, i)]
            fields = sum(d > 0 for d in chosen.comm_fields)
            if chosen.comm_agents[dead] > 0 and fields:
                asked += 1
                assert survivors[(k, i)].missed_fields >= fields, (k, i)
    print(f"after the kill: {asked} requests to agent {dead}, every one missed")
    assert asked > 0
