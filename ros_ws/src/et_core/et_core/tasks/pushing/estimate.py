"""Pushing's observation outside the batched simulator (the ROS graph, a real robot).

The graph's server must build exactly what :class:`et_core.tasks.pushing.env.PushingEnv`
builds. It does so through this module: :class:`SnapshotBuilder` turns one estimated world
state (:class:`WorldEstimate`) into the broadcast b and every agent's fields with the batched
env's own formulas (:mod:`et_core.tasks.pushing.fields`, in numpy: no torch import, so the robot
profile's server runs without torch); the agents lay out ``O_i`` with
:func:`et_core.layout.assemble_observation`, as ``TaskEnv.observe`` does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from et_core.layout import FieldLayout
from et_core.tasks.pushing.config import PushingConfig
from et_core.tasks.pushing.fields import BROADCAST_LABELS, FIELD_LAYOUT, broadcast_of, fields_of


@dataclass
class WorldEstimate:
    """Estimated pushing world state at one instant (world frame, SI units)."""

    payload_xy: np.ndarray
    """``(2,)`` [m]."""
    payload_yaw: float
    """[rad]."""
    payload_velocity: np.ndarray
    """``(2,)`` [m/s]."""
    payload_yaw_rate: float
    """[rad/s]."""
    robot_xy: np.ndarray
    """``(N, 2)`` [m]."""
    robot_yaw: np.ndarray
    """``(N,)`` [rad]."""
    robot_velocity: np.ndarray
    """``(N, 2)`` [m/s]."""
    robot_yaw_rate: np.ndarray
    """``(N,)`` [rad/s]."""
    applied_input: np.ndarray
    """``(N, 2)`` the inputs the robots last applied [u_v m/s, u_omega rad/s]."""


class SnapshotBuilder:
    """Broadcast b and agent fields from a :class:`WorldEstimate`, by the batched env's formulas.

    The estimate is already measured: no simulated noise, latency or loss on top (the config's
    randomization is the training's, not the graph's)."""

    def __init__(self, config: PushingConfig) -> None:
        self.layout: FieldLayout = FIELD_LAYOUT
        self.broadcast_labels = BROADCAST_LABELS
        self._goal = np.asarray(config.episode.goal_m, dtype=np.float64)
        self.goal_m: tuple[float, float] | None = None
        """The goal set with :meth:`set_goal` (None: the task's)."""

    def set_goal(self, x_m: float, y_m: float) -> None:
        """Use goal (x, y) [m] instead of the task's in the broadcast's x*^B."""
        self._goal = np.array([x_m, y_m], dtype=np.float64)
        self.goal_m = (float(x_m), float(y_m))

    def build(self, world: WorldEstimate) -> tuple[np.ndarray, np.ndarray]:
        """Returns ``b (len(broadcast_labels),)`` and ``fields (N, D)``."""

        def a(value) -> np.ndarray:
            return np.asarray(value, dtype=np.float64)

        broadcast = broadcast_of(
            a(world.payload_xy),
            a(world.payload_velocity),
            a(world.payload_yaw),
            a(world.payload_yaw_rate),
            self._goal,
            np,
        )
        fields = fields_of(
            a(world.payload_xy),
            a(world.payload_yaw),
            a(world.robot_xy),
            a(world.robot_velocity),
            a(world.robot_yaw),
            a(world.robot_yaw_rate),
            a(world.applied_input),
            np,
        )
        return np.asarray(broadcast), np.asarray(fields)


__all__ = ["SnapshotBuilder", "WorldEstimate"]
