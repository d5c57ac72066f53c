"""The simulator node's parameters (``et_core.contract``): free of ROS, torch and pymunk, so
the orchestrator (``et_graph.graph.GraphOptions``) and the launch file's params file read the
same defaults as the node."""

from __future__ import annotations

from dataclasses import dataclass

from et_core.contract import param
from et_core.mocap import DEFAULT_POSE_RELIABILITY, POSE_RELIABILITY_CHOICES
from et_core.shared_defaults import RESEND_AFTER_S

MODES = ("lockstep", "realtime")
CONTACT_MODELS = ("spring", "rigid")
"""``et_sim.world.CONTACT_MODELS`` (tests/graph/test_contracts.py keeps them equal)."""
FAILURES = {"config": None, "enabled": True, "disabled": False}
"""Parameter value -> ``PushingSimulation``'s ``failure_enabled`` (not on/off: YAML would read
those as booleans)."""


@dataclass(frozen=True)
class SimParameters:
    """Every parameter of ``et_sim`` (read once at start-up: all read-only)."""

    task: str = param(
        "pushing", "task name or task YAML path (any registered task: pushing, transport, ...)"
    )
    """The task config every node of the graph loads."""
    mode: str = param(
        "lockstep", "lockstep (wait for every agent each step) or realtime", choices=MODES
    )
    """lockstep: advance once every live agent has answered the step; realtime: a wall timer."""
    speed: float = param(1.0, "realtime: multiple of real time", low=0.01, high=100.0)
    mocap_rate_hz: float = param(
        120.0, "mocap pose rate per body", unit="Hz", low=1.0, high=10000.0
    )
    mocap_prefix: str = param("/vrpn_mocap", "pose topics are <mocap_prefix>/<body>/pose")
    frame_id: str = param("world", "frame of the published poses")
    lockstep_timeout_s: float = param(
        5.0,
        "lockstep: an agent silent this long is declared lost, its robot stops",
        unit="s",
        low=0.01,
        high=3600.0,
    )
    contact_model: str = param(
        "spring",
        "spring: the paper's penalty contacts, as trained; rigid: pymunk's collision solver",
        choices=CONTACT_MODELS,
    )
    failure: str = param(
        "config",
        "config: the task's actuator failure; enabled, disabled: forced on, off",
        choices=tuple(FAILURES),
    )
    teams: int = param(1, "independent teams in one world", low=1, high=16)
    team_spacing_m: float = param(
        3.0, "distance between the teams' origins along y", unit="m", low=0.0, high=1e3
    )
    robot_names: tuple = param(
        ("",), "the robots, in agent order", derived="robot_<i> for each of the task's agents"
    )
    payload_name: str = param("payload", "the payload's mocap body name")
    publish_clock: bool = param(
        True, "publish /clock and stamp sim time (false: wall-clock stamps, as a mocap driver)"
    )
    pose_reliability: str = param(
        DEFAULT_POSE_RELIABILITY,
        "mocap pose QoS: best_effort (as vrpn_mocap) or reliable",
        choices=POSE_RELIABILITY_CHOICES,
    )
    pose_noise_m: float = param(0.0, "mocap position noise std", unit="m", low=0.0, high=10.0)
    pose_noise_rad: float = param(0.0, "mocap yaw noise std", unit="rad", low=0.0, high=10.0)
    pose_dropout: float = param(
        0.0, "probability that a pose sample is not published", low=0.0, high=1.0
    )
    noise_seed: int = param(0, "seed of the mocap noise and dropouts", low=0, high=2**31 - 1)
    resend_after_s: float = param(
        RESEND_AFTER_S,
        "lockstep: re-send the step's poses and tick after this long",
        unit="s",
        low=0.001,
        high=60.0,
    )
    """One value with the server's (``et_core.shared_defaults.RESEND_AFTER_S`` says why)."""
