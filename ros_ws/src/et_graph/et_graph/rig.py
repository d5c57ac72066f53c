"""The robot-mode rig file: a motion-capture rig with its robots (``RigConfig``, ``load_rig``).

Plain data read from YAML (unknown keys are errors, see ``docs/rig.example.yaml``); no rclpy
import, so a rig file is checked on any machine. ``et_graph.robots`` runs a rig.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml
from et_core.config import build_dataclass
from et_core.names import ESTOP, absolute


@dataclass(frozen=True)
class RobotSpec:
    """One robot of the rig."""

    name: str
    """Robot name (agent i is the i-th robot listed)."""
    pose_topic: str
    """Its mocap pose topic (geometry_msgs/PoseStamped)."""
    cmd_topic: str
    """Where its driver takes velocity commands."""
    cmd_type: str = "twist"
    """twist (geometry_msgs/Twist) or twist_stamped (geometry_msgs/TwistStamped)."""


@dataclass(frozen=True)
class RigConfig:
    """A motion-capture rig with robots (YAML; unknown keys are errors)."""

    task: str
    """Task name or YAML path; its goal and layout are what the policy was trained for."""
    policy: str
    """Policy directory."""
    payload_pose_topic: str
    """The payload's mocap pose topic."""
    robots: tuple[RobotSpec, ...]
    """The robots, in agent order."""
    mocap_rate_hz: float = 120.0
    """Expected pose rate per body; pre-flight requires at least 80% of it."""
    workspace: tuple[float, float, float, float] = (-1.0, -1.5, 3.5, 1.5)
    """Geofence (x_min, y_min, x_max, y_max) [m] for every robot."""
    max_speed_mps: float = 0.0
    """Optional stricter |u_v| limit (0: the trained bound)."""
    max_turn_rate_radps: float = 0.0
    """Optional stricter |u_omega| limit (0: the trained bound)."""
    watchdog_s: float = 0.5
    """Mocap, broadcast or server older than this stops the robots [s]."""
    estop_topic: str = absolute(ESTOP)
    """Latched std_msgs/Bool e-stop (True = stop), with a heartbeat."""
    estop_timeout_s: float = 0.5
    """A heartbeat older than this stops the robots [s]."""
    dry_run: bool = False
    """Publish commands to <cmd_topic>_preview only."""
    discovery: str = "localhost"
    """localhost (default) or subnet: widening DDS discovery is an explicit deployment choice."""
    domain_id: int = 42


def load_rig(path: str | Path) -> RigConfig:
    """The rig file at ``path``; raises ``ConfigError`` for unknown keys or bad types and
    ``ValueError`` for a bad ``discovery`` or ``cmd_type``."""
    data = yaml.safe_load(Path(path).read_text())
    if isinstance(data, dict) and "robots" in data:
        data = dict(data, robots=[dict(r) for r in data["robots"]])
    rig = build_dataclass(RigConfig, data)
    if rig.discovery not in ("localhost", "subnet"):
        raise ValueError(f"discovery must be localhost or subnet, got {rig.discovery!r}")
    for robot in rig.robots:
        if robot.cmd_type not in ("twist", "twist_stamped"):
            raise ValueError(f"robots[{robot.name}].cmd_type must be twist or twist_stamped")
    return rig
