"""The simulator node's messages and pose QoS, built from plain values (``et_sim.sim_node``
publishes them)."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from et_core.mocap import quaternion_from_yaw
from et_interfaces.msg import EpisodeResult
from geometry_msgs.msg import PoseStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from et_sim.sim_logic import EpisodeOutcome


def to_time(seconds: float) -> Time:
    sec = math.floor(seconds + 1e-10)
    return Time(sec=int(sec), nanosec=min(round((seconds - sec) * 1e9), 999_999_999))


def pose_qos(best_effort: bool) -> QoSProfile:
    """Sensor-data QoS as a mocap driver offers it, but a deeper history: in lockstep a
    control period's samples leave in one burst. Reliable poses keep all samples (a slow
    reader then slows the lockstep down instead of losing data)."""
    if best_effort:
        return QoSProfile(
            depth=100,
            reliability=qos_profile_sensor_data.reliability,
            durability=qos_profile_sensor_data.durability,
        )
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)


def pose_msg(stamp: Time, frame_id: str, pose: tuple[float, float, float]) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y = float(pose[0]), float(pose[1])
    qx, qy, qz, qw = quaternion_from_yaw(pose[2])
    msg.pose.orientation.x, msg.pose.orientation.y = qx, qy
    msg.pose.orientation.z, msg.pose.orientation.w = qz, qw
    return msg


def result_msg(out: EpisodeOutcome, stamp: Time, frame_id: str) -> EpisodeResult:
    result = EpisodeResult(
        episode=out.episode,
        seed=out.seed,
        steps=out.steps,
        success=out.success,
        final_distance_m=out.final_distance_m,
        performance=out.performance,
        lost_agents=out.lost_agents,
    )
    result.header.stamp = stamp
    result.header.frame_id = frame_id
    return result
