"""The nodes' parameter contracts (et_core.contract): one source for every node's declarations,
the orchestrator's bring-up, the launch file's params file and agent_group's flags."""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from et_agent import agent_group
from et_agent.contract import AgentParameters
from et_core import contract as c
from et_graph import bringup, params_file
from et_graph.graph import Graph, GraphOptions, executable
from et_server.contract import RecorderParameters, ServerParameters
from et_sim.contract import SimParameters

ROOT = Path(__file__).resolve().parents[2]
CONTRACTS = [SimParameters, ServerParameters, RecorderParameters, AgentParameters]
NODE_MODULES = [
    "et_sim/et_sim/sim_node.py",
    "et_server/et_server/server_node.py",
    "et_server/et_server/recorder_node.py",
    "et_agent/et_agent/agent_node.py",
    "et_agent/et_agent/agent_group.py",
]
POLICY = ROOT / "policies" / "pushing-event"


@pytest.mark.parametrize("contract", CONTRACTS, ids=lambda k: k.__name__)
def test_every_field_is_described_and_its_default_is_allowed(contract):
    assert dataclasses.is_dataclass(contract) and contract.__dataclass_params__.frozen
    for s in c.specs(contract):
        assert s.description, s.name
        if not s.derived:
            assert s.check(s.default) == s.default
        if s.choices:
            assert s.default in s.choices, s.name
    contract()  # every field has a default


def test_a_refused_value_is_one_line_naming_the_parameter_and_what_it_allows():
    with pytest.raises(ValueError, match=r"^parameter cmd_type must be one of \['', 'twist', "):
        c.spec(AgentParameters, "cmd_type").check("bogus")
    with pytest.raises(ValueError, match=r"^parameter teams must be in \[1, 16\], got 0$"):
        c.spec(SimParameters, "teams").check(0)
    with pytest.raises(ValueError, match="must be a int"):
        c.spec(SimParameters, "teams").check(True)
    with pytest.raises(ValueError, match="SimParameters has no parameter 'speeed'"):
        c.checked(SimParameters, {"speeed": 1.0})


def test_the_contact_models_are_the_worlds():
    from et_core.tasks.pushing.world import CONTACT_MODELS as WORLD
    from et_sim.contract import CONTACT_MODELS

    assert CONTACT_MODELS == WORLD


def test_the_command_types_are_the_codecs():
    from et_agent.contract import COMMAND_KINDS
    from et_ros.commands import CODECS

    assert COMMAND_KINDS == tuple(CODECS)


def test_the_orchestrators_defaults_are_the_simulators():
    options = GraphOptions()
    for f in dataclasses.fields(GraphOptions):
        if f.name in {s.name for s in c.specs(SimParameters)}:
            assert getattr(options, f.name) == c.default(SimParameters, f.name), f.name
    assert bringup.REQUEST_BUDGET_S["realtime"] == c.default(AgentParameters, "request_budget_s")
    assert bringup.STALE_BROADCAST_S == c.default(AgentParameters, "stale_after_s")


def test_the_resend_default_is_one_value():
    assert c.default(SimParameters, "resend_after_s") == c.default(
        ServerParameters, "resend_after_s"
    )


def test_a_plan_with_an_unknown_parameter_or_value_is_refused():
    with pytest.raises(ValueError, match="has no parameter 'speeed'"):
        bringup.NodeSpec("sim", "et_sim", "sim_node", "et_sim", parameters={"speeed": 1.0})
    with pytest.raises(ValueError, match="parameter mode must be one of"):
        bringup.node_specs(GraphOptions(policy="p", mode="fast"), 3)


def test_the_committed_params_file_is_the_contracts():
    assert params_file.PATH.read_text() == params_file.render(), (
        "regenerate it: python -m et_graph.params_file"
    )
    content = yaml.safe_load(params_file.PATH.read_text())
    for node, section in content.items():
        executable_ = params_file.SECTIONS[node][0]
        c.checked(bringup.CONTRACTS[executable_], section["ros__parameters"])


def test_agent_group_flags_are_the_contracts():
    parser = argparse.ArgumentParser()
    c.add_flags(parser, AgentParameters, exclude=agent_group.PER_AGENT)
    flags = {a.dest for a in parser._actions if a.dest != "help"}
    expected = {s.name for s in c.specs(AgentParameters) if not s.derived}
    assert flags == expected - set(agent_group.PER_AGENT)
    # Only what is given reaches the nodes; the rest keeps the contract's default.
    options = agent_group.parse(
        ["--policy", "p", "--request-budget-s", "0.3", "--workspace", "0", "0", "1", "1",
         "--agent", ":0:robot_0"]
    )  # fmt: skip
    assert vars(options) == {
        "policy": "p",
        "request_budget_s": 0.3,
        "workspace": [0.0, 0.0, 1.0, 1.0],
        "agent": [":0:robot_0"],
    }


@pytest.mark.parametrize("module", NODE_MODULES)
def test_node_modules_are_wiring_only(module):
    lines = len((ROOT / "ros_ws" / "src" / module).read_text().splitlines())
    assert lines <= 250, f"{module}: {lines} lines"


# ---- real nodes ---------------------------------------------------------------------------
BAD = [
    ("et_agent", "agent_node", "cmd_type:=bogus", "cmd_type must be one of ['', 'twist', 'twist_stamped', 'wrench'"),
    ("et_sim", "sim_node", "contact_model:=pymunk", "contact_model must be one of ['spring', 'rigid']"),
    ("et_sim", "sim_node", "mode:=fast", "mode must be one of ['lockstep', 'realtime']"),
    ("et_server", "server_node", "snapshot_trigger:=x", "snapshot_trigger must be one of ['tick', 'timer']"),
    ("et_server", "server_node", "applied_input_type:=twisted", "applied_input_type must be one of"),
    ("et_sim", "sim_node", "failure:=always", "failure must be one of ['config', 'enabled', 'disabled']"),
    ("et_sim", "sim_node", "pose_dropout:=1.5", "Parameter pose_dropout out of range"),
    ("et_agent", "agent_node", "stale_after_s:=0.0", "Parameter stale_after_s out of range"),
]  # fmt: skip


@pytest.mark.parametrize(("package", "node", "parameter", "message"), BAD)
def test_an_unknown_choice_or_out_of_range_value_exits_2_with_one_line(
    package, node, parameter, message
):
    result = subprocess.run(
        [executable(package, node), "--ros-args", "-p", parameter],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2, result.stderr[-2000:]
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert message in result.stderr and parameter.split(":=")[0] in result.stderr


NODES = [
    ("sim", "et_sim", "sim_node", "/et_sim", SimParameters, []),
    ("server", "et_server", "server_node", "/et_server", ServerParameters, []),
    ("recorder", "et_server", "recorder_node", "/et_recorder", RecorderParameters, ["output"]),
    ("agent", "et_agent", "agent_node", "/et_agent_robot_0", AgentParameters, ["policy"]),
]


def test_every_running_nodes_declarations_are_its_contract(tmp_path):
    """What `ros2 param list/describe/get` shows of each real node is its contract: the same
    names, the contract's defaults (derived ones as the node derives them), ranges, and
    read-only descriptors."""
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters
    from rclpy.parameter import parameter_value_to_python

    given = {"output": str(tmp_path / "r.mcap"), "policy": str(POLICY)}
    graph = Graph(GraphOptions(policy="", log_dir=str(tmp_path / "logs")))
    for process, package, exe, _node, _contract, args in NODES:
        ros_args = [a for name in args for a in ("-p", f"{name}:={given[name]}")]
        graph.start_process(process, [executable(package, exe), "--ros-args", *ros_args])
    derived = {
        "robot_names": ["robot_0", "robot_1", "robot_2"],
        "robot_name": "robot_0",
        "cmd_topic": "/robot_0/cmd_vel",
        "mocap_pose_topic": "/vrpn_mocap/robot_0/pose",
    }
    try:
        graph.init_ros()
        for _process, _package, _exe, node, contract, _args in NODES:
            listing = graph.node.create_client(ListParameters, f"{node}/list_parameters")
            deadline = time.monotonic() + 60
            while not listing.service_is_ready() and time.monotonic() < deadline:
                graph.spin_for(0.1)
            names = [
                n
                for n in graph.call(listing, ListParameters.Request(), timeout_s=30.0).result.names
                if n not in ("use_sim_time", "start_type_description_service")
            ]
            specs = {s.name: s for s in c.specs(contract)}
            assert sorted(names) == sorted(specs), node
            describe = graph.node.create_client(DescribeParameters, f"{node}/describe_parameters")
            descriptors = graph.call(
                describe, DescribeParameters.Request(names=names), timeout_s=30.0
            ).descriptors
            getter = graph.node.create_client(GetParameters, f"{node}/get_parameters")
            values = graph.call(getter, GetParameters.Request(names=names), timeout_s=30.0).values
            for name, d, v in zip(names, descriptors, values):
                s = specs[name]
                assert d.read_only and d.description == s.text(), (node, name)
                value = parameter_value_to_python(v)
                expected = derived[name] if s.derived else given.get(name, s.default)
                if isinstance(expected, tuple):
                    expected = list(expected)
                assert value == expected, (node, name)
                ranges = list(d.integer_range) + list(d.floating_point_range)
                if s.low is None:
                    assert not ranges, (node, name)
                else:
                    assert (ranges[0].from_value, ranges[0].to_value) == (s.low, s.high)
                    kind = ParameterType.PARAMETER_INTEGER if s.kind is int else None
                    assert kind is None or d.type == kind, (node, name)
                if s.choices:
                    assert d.additional_constraints == f"one of {', '.join(s.choices)}"
    finally:
        graph.stop()
