"""Transport's observation formulas (broadcast b and the agents' fields), written once for any
array module: the batched env calls them on ``(B, ...)`` torch tensors, the graph's snapshot
builder (:mod:`et_core.tasks.transport.estimate`) on one estimate in numpy, without torch.

Fields (L = 3, D = 6), world frame: agent position (2), agent velocity (2, v + omega x r),
applied force (2). Broadcast b = [x (2), v (2), theta, omega, x* (2)].
"""

from __future__ import annotations

from types import ModuleType

from et_core.geometry import Array, wrap_angle
from et_core.layout import FieldLayout

FIELD_LAYOUT = FieldLayout(names=("position", "velocity", "force"), sizes=(2, 2, 2))
BROADCAST_LABELS = ("x", "y", "vx", "vy", "theta", "omega", "goal_x", "goal_y")


def lever_arms(yaw: Array, attach: Array, xp: ModuleType) -> Array:
    """``(..., N, 2)`` attachment points relative to the centre, world frame, from the
    payload's ``yaw (...)`` and the attachment points ``attach (N, 2)`` (payload frame)."""
    c, s = xp.cos(yaw)[..., None], xp.sin(yaw)[..., None]
    ax, ay = attach[:, 0], attach[:, 1]
    return xp.stack([c * ax - s * ay, s * ax + c * ay], -1)


def broadcast_of(
    position: Array, velocity: Array, yaw: Array, yaw_rate: Array, goal: Array, xp: ModuleType
) -> Array:
    """b ``(..., 8)`` from the payload's ``position, velocity (..., 2)``, ``yaw, yaw_rate (...)``
    and the goal ``(..., 2)`` (world frame)."""
    return xp.concatenate(
        [position, velocity, wrap_angle(yaw)[..., None], yaw_rate[..., None], goal], -1
    )


def fields_of(
    position: Array,
    velocity: Array,
    yaw: Array,
    yaw_rate: Array,
    attach: Array,
    applied_input: Array,
    xp: ModuleType,
) -> Array:
    """Every agent's fields ``(..., N, 6)`` from the payload's ``position, velocity (..., 2)``,
    ``yaw, yaw_rate (...)``, the attachment points ``attach (N, 2)`` of the agents wanted and
    their applied forces ``(..., N, 2)``."""
    arms = lever_arms(yaw, attach, xp)
    w = yaw_rate[..., None]
    spin = xp.stack([-w * arms[..., 1], w * arms[..., 0]], -1)
    return xp.concatenate(
        [position[..., None, :] + arms, velocity[..., None, :] + spin, applied_input], -1
    )


__all__ = ["BROADCAST_LABELS", "FIELD_LAYOUT", "broadcast_of", "fields_of", "lever_arms"]
