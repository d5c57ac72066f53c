"""The agent node's parameters (``et_core.contract``), free of ROS: the node declares them,
``agent_group``'s flags and the orchestrator's bring-up are generated or checked from them."""

from __future__ import annotations

from dataclasses import dataclass

from et_core.contract import param
from et_core.names import ESTOP, absolute

COMMAND_KINDS = ("twist", "wrench")
"""``et_ros.commands.CODECS``' kinds (tests/graph/test_contracts.py keeps them equal)."""
CMD_TYPES = ("", *(f"{kind}{suffix}" for kind in COMMAND_KINDS for suffix in ("", "_stamped")))
SCENARIOS = ("client_server", "peer_to_peer")
"""The graph's scenarios: ``client_server`` (the server serves every robot's fields; the
default) and ``peer_to_peer`` (every agent serves its own robot's fields: et_agent.peer_node)."""
POSE_RELIABILITY = ("best_effort", "reliable")
"""``et_core.mocap.POSE_RELIABILITY_CHOICES`` (the server's)."""


@dataclass(frozen=True)
class AgentParameters:
    """Every parameter of ``et_agent`` (read once at start-up: all read-only)."""

    agent_index: int = param(0, "index i of this agent in the team (0 .. N-1)", low=0, high=255)
    request_budget_s: float = param(
        0.1,
        "wait at most this long for the server's answer; fields not answered by then count as "
        "not received",
        unit="s",
        low=1e-4,
        high=60.0,
    )
    """Counted from the broadcast's arrival. A decision must fit the 0.25 s control period in
    real time: 0.1 s leaves more than half of it. The real-time graph on a 2-core machine
    answered 95% of the steps within 0.05 s but missed 4-12% of the requested fields at that
    budget, 0.3% at 0.1 s and none at 0.15 s (scripts/bench_answer_budget.py,
    docs/benchmarks.md). ``agent_group`` used to default to 0.05 s; it reads this one now."""
    task: str = param("pushing", "task name (pushing, transport) or task YAML path: the policy's")
    policy: str = param("", "policy directory (with policy_runtime.json/.npz); required")
    robot_name: str = param("", "the robot this agent commands", derived="robot_<agent_index>")
    stale_after_s: float = param(
        0.5, "stop the robot when no broadcast came for this long", unit="s", low=0.01, high=600.0
    )
    dry_run: bool = param(False, "robot mode: publish commands on <cmd_topic>_preview only")
    cmd_topic: str = param(
        "",
        "command topic",
        derived="/<robot_name>/<the task's: cmd_vel for pushing, cmd_wrench for transport>, "
        "with _preview in dry run",
    )
    cmd_type: str = param(
        "",
        "the command message: the task's kind (twist for pushing, wrench for transport) or "
        "<kind>_stamped; '' = the task's kind, unstamped",
        choices=CMD_TYPES,
    )
    """The node also refuses a kind that is not its task's (a wrench for pushing)."""
    safety: bool = param(
        False,
        "robot mode: filter every command through the safety layer (clamp, watchdog, e-stop, "
        "geofence)",
    )
    workspace: tuple = param(
        (0.0,), "safety: geofence [x_min, y_min, x_max, y_max] in m ([0.0]: none)"
    )
    max_speed_mps: float = param(
        0.0, "safety: stricter |u_v| bound (0: the trained one)", unit="m/s", low=0.0, high=10.0
    )
    max_turn_rate_radps: float = param(
        0.0,
        "safety: stricter |u_omega| bound (0: the trained one)",
        unit="rad/s",
        low=0.0,
        high=20.0,
    )
    watchdog_s: float = param(
        0.5,
        "safety: zero when the mocap pose, broadcast or answers are older",
        unit="s",
        low=0.01,
        high=60.0,
    )
    use_estop: bool = param(True, "safety: require a live e-stop heartbeat to move")
    estop_timeout_s: float = param(
        0.5,
        "safety: an e-stop heartbeat older than this stops the robot",
        unit="s",
        low=0.01,
        high=60.0,
    )
    mocap_pose_topic: str = param(
        "", "safety: this robot's mocap pose topic", derived="/vrpn_mocap/<robot_name>/pose"
    )
    estop_topic: str = param(
        absolute(ESTOP), "safety: the latched std_msgs/Bool e-stop topic (True = stop)"
    )
    latch_file: str = param("", "safety: the e-stop latch's file: a restarted agent starts stopped")
    scenario: str = param(
        "client_server",
        "client_server (ask the server) or peer_to_peer (serve the own fields, ask the peers)",
        choices=SCENARIOS,
    )
    robot_names: tuple = param(
        ("",),
        "peer-to-peer: the team's robots, in agent order (their peer services)",
        derived="robot_<i> for each of the task's agents",
    )
    payload_name: str = param("payload", "peer-to-peer: the payload's mocap body name")
    mocap_prefix: str = param(
        "/vrpn_mocap", "peer-to-peer: mocap topics are <mocap_prefix>/<body>/pose"
    )
    origin_y_m: float = param(
        0.0,
        "peer-to-peer: this team's origin in a shared world (its mocap y is shifted by it)",
        unit="m",
        low=-1e3,
        high=1e3,
    )
    velocity_window: int = param(
        2, "peer-to-peer: mocap samples in the velocity estimate", low=2, high=1000
    )
    pose_reliability: str = param(
        "best_effort", "peer-to-peer: mocap pose QoS", choices=POSE_RELIABILITY
    )
    pose_queue_depth: int = param(100, "peer-to-peer: pose subscription depth", low=1, high=100000)
    snapshot_timeout_s: float = param(
        0.5,
        "peer-to-peer: freeze the own fields after this long even without every sample",
        unit="s",
        low=0.001,
        high=60.0,
    )
    stale_pose_after_s: float = param(
        0.5,
        "peer-to-peer: the own robot's pose older than this is not delivered",
        unit="s",
        low=0.001,
        high=60.0,
    )
    peer_defer_s: float = param(
        0.0,
        "peer-to-peer: a request for a step not frozen yet waits this long, then is refused "
        "(0: the answer budget)",
        unit="s",
        low=0.0,
        high=60.0,
    )


def _cmd_topic(v: dict) -> str:
    """``cmd_topic``'s default: the task's command topic of this robot (a preview in dry run)."""
    from et_core.tasks import command_spec  # the task registry: only when a node starts

    topic = f"/{v['robot_name']}/{command_spec(v['task']).topic}"
    return topic + ("_preview" if v["dry_run"] else "")


DERIVED = {
    "robot_name": lambda v: f"robot_{v['agent_index']}",
    "cmd_topic": _cmd_topic,
    "mocap_pose_topic": lambda v: f"/vrpn_mocap/{v['robot_name']}/pose",
    "robot_names": lambda v: _robot_names(v["task"]),
}
"""How the node computes its derived defaults (``et_ros.params.declare``) from the parameters
declared before them."""


def _robot_names(task: str) -> tuple:
    """``robot_names``' default: ``robot_<i>`` for each of the task's agents."""
    from et_core.config import load_task_config  # only when a node starts

    return tuple(f"robot_{i}" for i in range(load_task_config(task).num_agents))


def stamped_command(cmd_type: str, kind: str, task: str) -> bool:
    """Whether ``cmd_type`` is the stamped message of the task's command ``kind``; a
    ValueError of one line if it is another task's kind."""
    chosen = cmd_type or kind
    if chosen not in (kind, f"{kind}_stamped"):
        raise ValueError(
            f"parameter cmd_type must be {kind} or {kind}_stamped for task {task!r}, got {chosen!r}"
        )
    return chosen.endswith("_stamped")
