"""The graph's plan (et_graph.bringup): one source for the orchestrator and the launch file."""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

import pytest
import yaml
from et_core.contract import checked
from et_graph import bringup
from et_graph.graph import Graph, GraphOptions, executable

ET_GRAPH = Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "et_graph"


@pytest.mark.parametrize(
    "options",
    [
        GraphOptions(policy="policies/pushing-event", mode="realtime", record="/tmp/r.mcap"),
        GraphOptions(policy="policies/pushing-event", teams=2),
        GraphOptions(policy="policies/pushing-event", teams=2, scenario="peer_to_peer"),
    ],
    ids=["realtime-recorded", "lockstep-two-teams", "peer-to-peer-two-teams"],
)
def test_every_planned_node_exists_and_every_parameter_is_declared_in_range(options):
    specs = bringup.node_specs(options, 3)
    names = [(s.namespace, s.node_name) for s in specs]
    assert len(names) == len(set(names)), "node names must be unique"
    assert len({s.process for s in specs}) == len(specs)
    for spec in specs:
        assert Path(executable(spec.package, spec.executable)).exists()
        contract = bringup.CONTRACTS[(spec.package, spec.executable)]
        assert checked(contract, spec.parameters) == spec.parameters
    agents = [s for s in specs if s.package == "et_agent"]
    assert len(agents) == 3 * options.teams
    assert {s.node_name for s in agents} == {
        f"et_agent_robot_{k}" for k in range(3 * options.teams)
    }
    budget = agents[0].parameters["request_budget_s"]
    assert budget == bringup.REQUEST_BUDGET_S[options.mode]


def test_the_orchestrator_starts_exactly_the_plan(tmp_path):
    options = GraphOptions(
        policy="policies/pushing-event", mode="realtime", log_dir=str(tmp_path), record="x.mcap"
    )
    started: dict[str, list[str]] = {}

    class Dry(Graph):
        def start_process(self, name, command, env=None):
            started[name] = command

        def init_ros(self):
            pass

    Dry(options).start()
    specs = bringup.node_specs(options, 3)
    assert list(started) == [s.process for s in specs]
    for spec in specs:
        assert started[spec.process][1:] == bringup.ros_args(spec)
    agent = started["agent_1"]
    for arg in ("__node:=et_agent_robot_1", "request_budget_s:=0.1"):
        assert arg in agent
    assert not any("use_sim_time" in arg for arg in agent)  # it stamps nothing of its own
    assert "use_sim_time:=true" in started["server"]  # the future-stamp check's time base


def test_parameter_args_are_what_ros_args_parse():
    assert bringup.parameter_arg("use_sim_time", True) == "use_sim_time:=true"
    assert bringup.parameter_arg("robot_names", ["robot_3", "robot_4"]) == (
        "robot_names:=[robot_3,robot_4]"
    )
    assert bringup.parameter_arg("speed", 1.0) == "speed:=1.0"


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_the_shipped_params_file_holds_the_orchestrators_defaults(mode):
    """Applied on top of the plan (the launch file), it changes nothing the plan sets."""
    content = yaml.safe_load((ET_GRAPH / "config" / "sim_graph.params.yaml").read_text())
    specs = bringup.node_specs(GraphOptions(policy="p", mode=mode, record="r.mcap"), 3)
    planned = bringup.params_file_content(specs)
    for node, section in content.items():
        assert node in planned, f"{node} is not a node of the graph"
        for name, value in section["ros__parameters"].items():
            if name in planned[node]["ros__parameters"]:
                assert planned[node]["ros__parameters"][name] == value, f"{node}.{name}"


@pytest.mark.skipif(
    importlib.util.find_spec("launch_ros") is None,
    reason="launch/launch_ros are not on PyPI: tested in the Docker image (apt ROS)",
)
def test_the_launch_file_builds():  # pragma: no cover - needs an apt ROS install
    spec = importlib.util.spec_from_file_location(
        "sim_graph_launch", ET_GRAPH / "launch" / "sim_graph.launch.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    assert len(description.entities) == 6


@pytest.mark.parametrize(
    ("mode", "reliability", "timeout_s"),
    [
        ("lockstep", "reliable", 2.5),
        ("lockstep", "best_effort", None),
        ("realtime", "reliable", None),
    ],
)
def test_a_lockstep_server_with_lossless_poses_waits_for_them(mode, reliability, timeout_s):
    """Reliable poses in lockstep cannot be lost: the server waits for them (half the
    simulator's wait for the agents), not the 0.5 s meant for best-effort samples."""
    options = GraphOptions(
        policy="p", mode=mode, pose_reliability=reliability, lockstep_timeout_s=5.0
    )
    (server,) = [s for s in bringup.node_specs(options, 3) if s.executable == "server_node"]
    assert server.parameters.get("snapshot_timeout_s") == timeout_s
