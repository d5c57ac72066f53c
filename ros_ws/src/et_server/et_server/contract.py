"""The server's and the recorder's parameters (``et_core.contract``), free of ROS."""

from __future__ import annotations

from dataclasses import dataclass

from et_core.contract import param
from et_core.mocap import DEFAULT_POSE_RELIABILITY, POSE_RELIABILITY_CHOICES
from et_core.shared_defaults import RESEND_AFTER_S

SNAPSHOT_TRIGGERS = ("tick", "timer")
APPLIED_INPUT_TYPES = ("stamped", "plain")


@dataclass(frozen=True)
class ServerParameters:
    """Every parameter of ``et_server`` (read once at start-up: all read-only)."""

    task: str = param("pushing", "task name or task YAML path (any registered task)")
    mocap_prefix: str = param("/vrpn_mocap", "mocap topics are <mocap_prefix>/<body>/<pose_suffix>")
    pose_suffix: str = param("pose", "see mocap_prefix")
    robot_names: tuple = param(
        ("",), "the robots, in agent order", derived="robot_<i> for each of the task's agents"
    )
    payload_name: str = param("payload", "the payload's mocap body name")
    applied_input_topic: str = param(
        "",
        "the robots' applied inputs: /<robot>/<applied_input_topic> ('' = the task's: "
        "applied_cmd_vel for pushing, applied_wrench for transport)",
    )
    snapshot_timeout_s: float = param(
        0.5,
        "freeze a step's snapshot after this long even without every pose",
        unit="s",
        low=0.001,
        high=60.0,
    )
    origin_y_m: float = param(
        0.0,
        "this team's origin in a shared world (its mocap y is shifted by it)",
        unit="m",
        low=-1e3,
        high=1e3,
    )
    velocity_window: int = param(
        2, "mocap samples in the least-squares velocity estimate", low=2, high=1000
    )
    stale_after_s: float = param(
        0.5, "a body's pose older than this is not delivered", unit="s", low=0.001, high=60.0
    )
    requests_per_step: int = param(
        4,
        "rejected requests per agent service and step still published as events",
        low=0,
        high=10000,
    )
    state_file: str = param(
        "", "where the running episode's ledger and poses are kept for a restart ('' = off)"
    )
    pose_topics: tuple = param(
        ("",), "per body, payload first: remapped pose topics ([''] = the mocap_prefix scheme)"
    )
    pose_queue_depth: int = param(
        100,
        "pose subscription depth (a lockstep step's samples arrive in one burst)",
        low=1,
        high=100000,
    )
    pose_reliability: str = param(
        DEFAULT_POSE_RELIABILITY,
        "best_effort (matches any publisher) or reliable (loses no sample)",
        choices=POSE_RELIABILITY_CHOICES,
    )
    snapshot_trigger: str = param(
        "tick",
        "tick: freeze on the simulator's tick; timer: every control period (robot mode)",
        choices=SNAPSHOT_TRIGGERS,
    )
    applied_input_type: str = param(
        "stamped",
        "stamped (the task's command kind with a header: TwistStamped, WrenchStamped) or plain "
        "(Twist, Wrench: stamped on arrival)",
        choices=APPLIED_INPUT_TYPES,
    )
    resend_after_s: float = param(
        RESEND_AFTER_S,
        "re-send the broadcast to agents that have not asked yet after this long",
        unit="s",
        low=0.001,
        high=60.0,
    )
    """One value with the simulator's (``et_core.shared_defaults.RESEND_AFTER_S`` says why)."""
    serve_fields: bool = param(
        True,
        "client-server: serve the agents' field requests; false: peer-to-peer, broadcast b only",
    )


@dataclass(frozen=True)
class RecorderParameters:
    """Every parameter of ``et_recorder`` (read once at start-up: all read-only)."""

    output: str = param("run.mcap", "the MCAP file to write")
    topic_prefixes: tuple = param(
        ("/vrpn_mocap/", "/et/", "/clock", "/robot_", "/team_"),
        "record every topic whose name starts with one of these",
    )
    flush_period_s: float = param(
        0.5,
        "close a chunk this often: a killed recorder loses at most this much",
        unit="s",
        low=0.01,
        high=3600.0,
    )
