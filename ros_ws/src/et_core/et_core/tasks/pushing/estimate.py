"""Pushing's observation outside the batched simulator (the ROS graph, a real robot).

The graph's server must build exactly what :class:`et_core.tasks.pushing.env.PushingEnv`
builds. It does so through :class:`PushingSnapshotBuilder`: the broadcast b and every agent's
fields from the bodies' estimates with the batched env's own formulas
(:mod:`et_core.tasks.pushing.fields`, in numpy: no torch import, so the robot profile's server
runs without torch); the agents lay out ``O_i`` with :func:`et_core.layout.assemble_observation`,
as ``TaskEnv.observe`` does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from et_core.tasks.graph import BodyEstimate, SnapshotBuilder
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

    def bodies(self) -> list[BodyEstimate]:
        """Every body's estimate, payload first (what a snapshot builder takes)."""
        payload = BodyEstimate(
            np.asarray(self.payload_xy, float),
            float(self.payload_yaw),
            np.asarray(self.payload_velocity, float),
            float(self.payload_yaw_rate),
        )
        robots = [
            BodyEstimate(np.asarray(xy, float), float(yaw), np.asarray(v, float), float(w))
            for xy, yaw, v, w in zip(
                self.robot_xy, self.robot_yaw, self.robot_velocity, self.robot_yaw_rate
            )
        ]
        return [payload, *robots]


def _array(value) -> np.ndarray:
    return np.asarray(value, dtype=np.float64)


class PushingSnapshotBuilder(SnapshotBuilder):
    """Pushing's b and fields from body estimates, by the batched env's formulas. The goal is
    the task's (or the operator's, :meth:`set_goal`), as on real robots."""

    layout = FIELD_LAYOUT
    broadcast_labels = BROADCAST_LABELS

    def __init__(self, config: PushingConfig) -> None:
        super().__init__(config.episode.goal_m)

    def broadcast(self, payload: BodyEstimate) -> np.ndarray:
        return np.asarray(
            broadcast_of(
                _array(payload.xy),
                _array(payload.velocity),
                _array(payload.yaw),
                _array(payload.yaw_rate),
                self.goal,
                np,
            )
        )

    def fields(
        self,
        payload: BodyEstimate,
        robots: Sequence[BodyEstimate],
        applied_input: np.ndarray,
        indices: Sequence[int],
    ) -> np.ndarray:
        return np.asarray(
            fields_of(
                payload.xy,
                _array(payload.yaw),
                np.array([r.xy for r in robots], dtype=np.float64).reshape(-1, 2),
                np.array([r.velocity for r in robots], dtype=np.float64).reshape(-1, 2),
                np.array([r.yaw for r in robots], dtype=np.float64),
                np.array([r.yaw_rate for r in robots], dtype=np.float64),
                np.asarray(applied_input, dtype=np.float64).reshape(-1, 2),
                np,
            )
        )


__all__ = ["PushingSnapshotBuilder", "WorldEstimate"]
