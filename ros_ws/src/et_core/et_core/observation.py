"""One agent's observation outside the batched simulator (the ROS graph, a real robot).

The graph's server and agents must build exactly what :class:`et_core.envs.base.TaskEnv` builds.
They do so through this module: :class:`SnapshotBuilder` turns one estimated world state into
the broadcast b and every agent's fields by running the batched env's own code at B = 1, and
:func:`assemble_observation` lays out ``O_i`` as ``TaskEnv.observe`` does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import torch

from et_core.config import PushingConfig, RandomizationConfig
from et_core.envs.pushing import PushingEnv, PushingState
from et_core.layout import FieldLayout, assemble_observation  # noqa: F401 - re-exported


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
    """Broadcast b and agent fields from a :class:`WorldEstimate`, by the batched env's code."""

    def __init__(self, config: PushingConfig) -> None:
        # The world estimate is already measured: no simulated noise, latency or loss on top.
        nominal = dataclasses.replace(config, randomization=RandomizationConfig())
        self._env = PushingEnv(nominal, 1, comm_mode="none", dtype=torch.float64)
        self._env.reset([0])
        self.layout: FieldLayout = self._env.field_layout
        self.broadcast_labels = self._env.broadcast_labels
        self.goal_m: tuple[float, float] | None = None
        """The goal set with :meth:`set_goal` (None: the task's)."""

    def set_goal(self, x_m: float, y_m: float) -> None:
        """Use goal (x, y) [m] instead of the task's in the broadcast's x*^B."""
        self._env.set_goal(x_m, y_m)
        self.goal_m = (float(x_m), float(y_m))

    def build(self, world: WorldEstimate) -> tuple[np.ndarray, np.ndarray]:
        """Returns ``b (len(broadcast_labels),)`` and ``fields (N, D)``."""

        def t(value) -> torch.Tensor:
            return torch.as_tensor(np.asarray(value, dtype=np.float64)).unsqueeze(0)

        self._env.set_physics_state(
            PushingState(
                t(world.payload_xy),
                t(world.payload_velocity),
                t(world.payload_yaw),
                t(world.payload_yaw_rate),
                t(world.robot_xy),
                t(world.robot_velocity),
                t(world.robot_yaw),
                t(world.robot_yaw_rate),
            )
        )
        self._env.last_input = t(world.applied_input)
        return self._env.broadcast()[0].numpy(), self._env.agent_fields()[0].numpy()
