"""The server's pose subscription QoS and the messages it builds from plain values (rclpy)."""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from et_core.mocap import POSE_RELIABILITY_CHOICES, yaw_from_quaternion
from et_interfaces.msg import PayloadBroadcast
from geometry_msgs.msg import PoseStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from et_server.cycle import stamp_seconds
from et_server.diagnostics import Row
from et_server.server_logic import Snapshot

POSE_RELIABILITY = dict(
    zip(POSE_RELIABILITY_CHOICES, (ReliabilityPolicy.BEST_EFFORT, ReliabilityPolicy.RELIABLE))
)


def pose_qos(depth: int, reliability: str) -> QoSProfile:
    """Best effort (reliable publishers match too) with a deep queue: in lockstep a control
    period's samples (30 at 120 Hz) arrive in one burst, and sensor QoS's depth of 5 would drop
    some of them at random, so the finite-difference velocity would span a different interval
    from run to run. ``best_effort`` matches any publisher; ``reliable`` (only against a
    reliable publisher, e.g. the simulator with pose_reliability:=reliable) loses no sample,
    so a lockstep run is the offline episode exactly: a best-effort reader may drop samples
    under CPU load."""
    return QoSProfile(
        depth=depth,
        reliability=POSE_RELIABILITY[reliability],
        durability=qos_profile_sensor_data.durability,
    )


def pose_sample(msg: PoseStamped, origin_y_m: float) -> tuple[float, float, float, float, float]:
    """``(stamp_s, x, y, yaw, quaternion_norm)`` of a mocap pose, in the team's frame."""
    q = msg.pose.orientation
    return (
        stamp_seconds(msg.header.stamp),
        msg.pose.position.x,
        msg.pose.position.y - origin_y_m,
        yaw_from_quaternion(q.x, q.y, q.z, q.w),
        math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w),
    )


def broadcast_msg(snapshot: Snapshot, labels: list[str], stamp) -> PayloadBroadcast:
    msg = PayloadBroadcast(
        episode=snapshot.episode,
        step=snapshot.step,
        values=snapshot.broadcast.tolist(),
        labels=labels,
    )
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
    return msg


def diagnostic_array(rows: list[Row], stamp) -> DiagnosticArray:
    array = DiagnosticArray()
    array.header.stamp = stamp
    for row in rows:
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if row.warn else DiagnosticStatus.OK,
            name=row.name,
            message=row.message,
            hardware_id=row.hardware_id,
        )
        status.values = [KeyValue(key=k, value=v) for k, v in row.values]
        array.status.append(status)
    return array
