"""The graph's nodes as data: which executable, node name, namespace and parameters each has.

One plan for both ways of starting the graph: the launch-free orchestrator
(:class:`et_graph.graph.Graph` turns each :class:`NodeSpec` into a ``--ros-args`` command line)
and the launch file of an apt or Docker install (``ros2 launch et_graph sim_graph.launch.py``,
``launch/sim_graph.launch.py`` turns each into a ``launch_ros`` ``Node``). No rclpy or launch
import here, so the plan is tested on any machine.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from et_agent.contract import AgentParameters
from et_core.contract import checked, default
from et_core.names import agent_node_name
from et_server.contract import RecorderParameters, ServerParameters
from et_sim.contract import SimParameters

REQUEST_BUDGET_S = {"lockstep": 1.0, "realtime": default(AgentParameters, "request_budget_s")}
"""How long an agent waits for its field answers, by mode: a decision must fit the 0.25 s period
in real time (``AgentParameters.request_budget_s``); in lockstep the simulator waits for the
agents anyway."""

REALTIME_BUDGET_SHARE = 0.4
"""Real time, a task with a shorter control period than pushing's 0.25 s (transport: 0.1 s):
the answer budget is at most this share of the period, so a decision still fits in it."""


def request_budget_s(mode: str, control_period_s: float) -> float:
    """The agents' default answer budget in ``mode`` for a task of ``control_period_s`` [s]."""
    if mode == "lockstep":
        return REQUEST_BUDGET_S["lockstep"]
    return min(REQUEST_BUDGET_S["realtime"], REALTIME_BUDGET_SHARE * control_period_s)


STALE_BROADCAST_S = default(AgentParameters, "stale_after_s")
"""Real time: an agent stops its robot when no broadcast came for this long [s]."""

CONTRACTS: dict[tuple[str, str], type] = {
    ("et_sim", "sim_node"): SimParameters,
    ("et_server", "server_node"): ServerParameters,
    ("et_server", "recorder_node"): RecorderParameters,
    ("et_agent", "agent_node"): AgentParameters,
}
"""Each node executable's parameter contract (``et_core.contract``)."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph, as ``ros2 run`` / ``launch_ros.actions.Node`` start it."""

    process: str
    """The orchestrator's name for its process (and log file): ``sim``, ``server``, ``agent_0``."""
    package: str
    executable: str
    node_name: str
    """The node's name (each node's default, or ``et_agent_<robot>`` for agents)."""
    namespace: str = ""
    """``""`` or ``/team_<t>`` (several teams in one world)."""
    parameters: dict[str, Any] = field(default_factory=dict)
    """Parameter name -> value, each a field of the node's contract (:data:`CONTRACTS`)."""
    rename: bool = False
    """Whether the node name differs from the executable's default (``-r __node:=``)."""

    def __post_init__(self) -> None:
        # A name the node does not declare, or a value it would refuse, fails here, before any
        # process starts (and in the plan's tests, on any machine).
        checked(CONTRACTS[(self.package, self.executable)], self.parameters)


def team_namespace(teams: int, team: int) -> str:
    """The namespace of team ``team`` (none when there is one team)."""
    return "" if teams == 1 else f"/team_{team}"


def server_process_name(teams: int, team: int) -> str:
    """The process name of team ``team``'s server: ``server`` plus its namespace with ``_``
    for ``/`` (``server``, ``server_team_1``); its log and state file are named after it."""
    return "server" + team_namespace(teams, team).replace("/", "_")


def team_robots(num_agents: int, team: int) -> list[str]:
    """The robot names of team ``team``: ``robot_<N * team + i>``."""
    return [f"robot_{num_agents * team + i}" for i in range(num_agents)]


def node_specs(options, num_agents: int, control_period_s: float = 0.25) -> list[NodeSpec]:
    """Every node of the graph ``options`` (an :class:`et_graph.graph.GraphOptions`) describes,
    in start order: simulator, one server per team, the recorder (when recording), one agent
    per robot. ``num_agents`` is the task's N, ``control_period_s`` its control period."""
    o = options
    policy = str(Path(o.policy).resolve()) if o.policy else ""
    peer_to_peer = getattr(o, "scenario", "client_server") == "peer_to_peer"
    if peer_to_peer and o.agents_per_process > 1:
        raise ValueError("the peer-to-peer scenario runs one agent per process")
    specs = [
        NodeSpec(
            "sim",
            "et_sim",
            "sim_node",
            "et_sim",
            parameters={
                "task": o.task,
                "mode": o.mode,
                "speed": o.speed,
                "mocap_rate_hz": o.mocap_rate_hz,
                "lockstep_timeout_s": o.lockstep_timeout_s,
                "failure": o.failure,
                "teams": o.teams,
                "team_spacing_m": o.team_spacing_m,
                "pose_reliability": o.pose_reliability,
            },
        )
    ]
    for team in range(o.teams):
        ns = team_namespace(o.teams, team)
        name = server_process_name(o.teams, team)
        parameters: dict[str, Any] = {"task": o.task}
        if o.teams > 1:
            parameters |= {
                "payload_name": f"payload_{team}",
                "robot_names": team_robots(num_agents, team),
                "origin_y_m": team * o.team_spacing_m,
            }
        parameters |= {
            "pose_reliability": o.pose_reliability,
            # The simulator's /clock is the poses' time base (the future-stamp check).
            "use_sim_time": True,
            # The episode's ledger survives a restart of this server.
            "state_file": str(Path(o.log_dir).resolve() / f"{name}.state.json"),
        }
        if o.mode == "lockstep" and o.pose_reliability == "reliable":
            # Nothing can be lost, so the freeze timeout only guards a stalled simulator: wait
            # half of what the simulator waits for the agents. (The server's 0.5 s default, for
            # best-effort samples that may never come, froze steps early with older poses on a
            # loaded CI machine.)
            parameters["snapshot_timeout_s"] = o.lockstep_timeout_s / 2
        if peer_to_peer:
            parameters["serve_fields"] = False  # a broadcaster only (et_server.broadcaster)
        specs.append(NodeSpec(name, "et_server", "server_node", "et_server", ns, parameters))
    if o.record:
        specs.append(
            NodeSpec(
                "recorder",
                "et_server",
                "recorder_node",
                "et_recorder",
                parameters={"output": str(Path(o.record).resolve())},
            )
        )
    budget_s = (
        o.request_budget_s
        if o.request_budget_s is not None
        else request_budget_s(o.mode, control_period_s)
    )
    # Lockstep: a step may take long on a loaded machine while the simulator waits; the
    # agents' stale-broadcast stop (for real time) would only add noise there.
    stale_s = o.lockstep_timeout_s if o.mode == "lockstep" else STALE_BROADCAST_S
    for team in range(o.teams):
        for i, robot in enumerate(team_robots(num_agents, team)):
            specs.append(
                NodeSpec(
                    f"agent_{i}" if o.teams == 1 else f"agent_{robot}",
                    "et_agent",
                    "agent_node",
                    agent_node_name(robot),
                    team_namespace(o.teams, team),
                    {
                        "task": o.task,
                        "agent_index": i,
                        "robot_name": robot,
                        "policy": policy,
                        "request_budget_s": budget_s,
                        "stale_after_s": stale_s,
                        # No /clock: in the simulated graph an agent stamps nothing of its own
                        # (Twist commands; its AgentStep carries the broadcast's sim stamp) and
                        # times its budget on the steady clock, so sim time would only cost it
                        # a /clock callback per mocap sample (120/s), CPU a flooded 2-core
                        # machine does not have.
                    }
                    | (
                        peer_parameters(o, num_agents, team, specs[1 + team])
                        if peer_to_peer
                        else {}
                    ),
                    rename=True,
                )
            )
    return specs


def peer_parameters(options, num_agents: int, team: int, server: NodeSpec) -> dict[str, Any]:
    """An agent's peer-to-peer parameters (et_agent.peer_node): the team's robots, its
    payload and origin, and the mocap QoS and freeze timeout its team's server uses."""
    o = options
    p = {
        "scenario": "peer_to_peer",
        "robot_names": team_robots(num_agents, team),
        "payload_name": server.parameters.get("payload_name", "payload"),
        "origin_y_m": float(server.parameters.get("origin_y_m", 0.0)),
        "pose_reliability": o.pose_reliability,
    }
    if "snapshot_timeout_s" in server.parameters:
        p["snapshot_timeout_s"] = server.parameters["snapshot_timeout_s"]
    return p


def parameter_arg(name: str, value: Any) -> str:
    """``name:=value`` as ``--ros-args -p`` reads it (YAML: lowercase booleans, ``[a,b]``)."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (list, tuple)):
        text = "[" + ",".join(str(v) for v in value) + "]"
    else:
        text = str(value)
    return f"{name}:={text}"


def ros_args(spec: NodeSpec) -> list[str]:
    """The ``--ros-args`` part of ``spec``'s command line."""
    args = ["--ros-args"]
    for name, value in spec.parameters.items():
        args += ["-p", parameter_arg(name, value)]
    if spec.rename:
        args += ["-r", f"__node:={spec.node_name}"]
    if spec.namespace:
        args += ["-r", f"__ns:={spec.namespace}"]
    return args


def params_file_content(specs: list[NodeSpec]) -> dict[str, dict[str, dict[str, Any]]]:
    """A ROS 2 parameters file (``<node>: {ros__parameters: {...}}``) holding ``specs``'s
    parameters: what ``ros2 run ... --ros-args --params-file`` and the launch file read."""
    content = {}
    for spec in specs:
        key = f"{spec.namespace}/{spec.node_name}" if spec.namespace else spec.node_name
        content[key] = {"ros__parameters": dict(spec.parameters)}
    return content


__all__ = [
    "CONTRACTS",
    "REQUEST_BUDGET_S",
    "STALE_BROADCAST_S",
    "NodeSpec",
    "node_specs",
    "parameter_arg",
    "params_file_content",
    "request_budget_s",
    "ros_args",
    "team_namespace",
    "team_robots",
]
