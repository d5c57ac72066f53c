"""Pushing's observation formulas (broadcast b and the agents' fields), written once for any
array module: the batched simulator calls them on ``(B, ...)`` torch tensors, the graph's server
(:class:`et_core.tasks.pushing.estimate.SnapshotBuilder`) on one world estimate in numpy,
without torch.

Fields (L = 6, D = 8), payload frame: position (2) relative to the payload centre, velocity (2,
the robot's world velocity rotated into the payload frame), yaw relative to the payload,
angular velocity, applied u_v, applied u_omega. Broadcast b = [x (2), v (2), theta, omega,
x*^B (2, goal relative to the payload, payload frame)].
"""

from __future__ import annotations

from types import ModuleType

from et_core.geometry import Array, to_frame, wrap_angle
from et_core.layout import FieldLayout

FIELD_LAYOUT = FieldLayout(
    names=("position", "velocity", "yaw", "angular_velocity", "u_v", "u_omega"),
    sizes=(2, 2, 1, 1, 1, 1),
)
BROADCAST_LABELS = ("x", "y", "vx", "vy", "theta", "omega", "goal_x_b", "goal_y_b")


def broadcast_of(
    position: Array, velocity: Array, yaw: Array, yaw_rate: Array, goal: Array, xp: ModuleType
) -> Array:
    """b ``(..., 8)`` from the payload's ``position, velocity (..., 2)``, ``yaw, yaw_rate (...)``
    and the goal ``(..., 2)`` (world frame); ``xp`` is ``torch`` or ``numpy``."""
    c, s = xp.cos(yaw), xp.sin(yaw)
    to_goal = goal - position
    gx, gy = to_frame(to_goal[..., 0], to_goal[..., 1], c, s)
    return xp.stack(
        [
            position[..., 0],
            position[..., 1],
            velocity[..., 0],
            velocity[..., 1],
            wrap_angle(yaw),
            yaw_rate,
            gx,
            gy,
        ],
        -1,
    )


def fields_of(
    position: Array,
    yaw: Array,
    robot_position: Array,
    robot_velocity: Array,
    robot_yaw: Array,
    robot_yaw_rate: Array,
    applied_input: Array,
    xp: ModuleType,
) -> Array:
    """Every robot's fields ``(..., N, 8)`` from the payload's ``position (..., 2)`` and
    ``yaw (...)`` and the robots' ``position, velocity (..., N, 2)``, ``yaw, yaw_rate (..., N)``
    and applied input ``(..., N, 2)``."""
    c, s = xp.cos(yaw)[..., None], xp.sin(yaw)[..., None]
    rel = robot_position - position[..., None, :]
    px, py = to_frame(rel[..., 0], rel[..., 1], c, s)
    vx, vy = to_frame(robot_velocity[..., 0], robot_velocity[..., 1], c, s)
    relative_yaw = wrap_angle(robot_yaw - yaw[..., None])
    return xp.stack(
        [
            px,
            py,
            vx,
            vy,
            relative_yaw,
            robot_yaw_rate,
            applied_input[..., 0],
            applied_input[..., 1],
        ],
        -1,
    )
