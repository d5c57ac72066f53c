"""What a task provides to the ROS graph beside its batched env (torch-free, ROS-free).

The simulator node, the observation server and the agents find a task's graph parts through
the registry (:mod:`et_core.tasks`: :func:`~et_core.tasks.make_world`,
:func:`~et_core.tasks.make_snapshot_builder`, :func:`~et_core.tasks.command_spec`) and import
no task's internals. A task provides:

- a **world** (:class:`TaskWorld`): one episode of the same physics as its batched env,
  stepped one dynamics step at a time, with the bodies a motion-capture system would see
  (``payload``, ``robot_0`` ... ``robot_{N-1}``) -- the simulator node publishes their poses;
- a **snapshot builder** (:class:`SnapshotBuilder`): the broadcast b and every agent's fields
  from the bodies' estimated poses and velocities and the robots' applied inputs, by the
  batched env's own formulas (numpy only: the robot profile's server and agents have no torch);
- a **command** (:class:`CommandSpec`): which ROS message carries an agent's control input
  ``u_i`` to its robot and back as the applied input (pushing: a velocity ``Twist``;
  transport: a force ``Wrench``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from et_core.layout import FieldLayout


@dataclass(frozen=True)
class BodyEstimate:
    """One body's estimated planar state at one instant (world frame, SI units): what
    :meth:`et_core.mocap.PoseTrack.estimate` gives."""

    xy: np.ndarray
    """``(2,)`` position [m]."""
    yaw: float
    """[rad]."""
    velocity: np.ndarray
    """``(2,)`` [m/s]."""
    yaw_rate: float
    """[rad/s]."""

    @classmethod
    def of(cls, estimate: tuple) -> BodyEstimate:
        """From a ``(xy, yaw, velocity, yaw_rate)`` tuple (``PoseTrack.estimate()``)."""
        xy, yaw, velocity, yaw_rate = estimate
        return cls(np.asarray(xy, float), float(yaw), np.asarray(velocity, float), float(yaw_rate))


@dataclass(frozen=True)
class CommandSpec:
    """How a task's control input travels between an agent, its robot and the server."""

    kind: str
    """``twist`` (``geometry_msgs/Twist``: ``u = [linear.x m/s, angular.z rad/s]``) or
    ``wrench`` (``geometry_msgs/Wrench``: ``u = [force.x N, force.y N]``, world frame)."""
    topic: str
    """The command topic of robot ``r`` is ``/<r>/<topic>``."""
    applied_topic: str
    """The input robot ``r`` actually applied, stamped: ``/<r>/<applied_topic>``."""


COMMAND_KINDS = ("twist", "wrench")
"""The command kinds the graph's nodes can carry (``et_ros.commands``)."""


def body_names(num_agents: int) -> list[str]:
    """The mocap bodies of a team in world-key form, payload first."""
    return ["payload", *(f"robot_{i}" for i in range(num_agents))]


class TaskWorld(Protocol):
    """One episode of a task's physics for the simulator node (float64, one dynamics step at
    a time). Contract:

    - ``reset(seed)``: the same initial state as the batched env's episode ``seed``;
    - ``step(u)``: one dynamics step with the applied inputs ``u (N, 2)`` (already clamped and
      zeroed for failed robots by the caller);
    - ``poses()``: ``{body: (x, y, yaw)}`` for :func:`body_names` (world frame);
    - ``failure()``: ``(robot, first control step)`` of this episode's actuator failure, or None;
    - ``control_bounds()``: ``(low (2,), high (2,))`` of ``u_i``;
    - ``distance_to_goal()`` [m]; ``goal_m`` the goal (settable: ``SetGoal``);
    - ``applied_input``: ``(N, 2)`` the inputs of the last step.
    """

    applied_input: np.ndarray
    goal_m: tuple[float, float]

    def reset(self, seed: int) -> None: ...
    def step(self, u: np.ndarray) -> None: ...
    def poses(self) -> dict[str, tuple[float, float, float]]: ...
    def failure(self) -> tuple[int, int] | None: ...
    def control_bounds(self) -> tuple[np.ndarray, np.ndarray]: ...
    def distance_to_goal(self) -> float: ...


class SnapshotBuilder:
    """Broadcast b and agent fields from body estimates (a task's subclass writes the
    formulas). The estimates are already measured: no simulated noise, latency or loss on top
    (the config's randomization is the training's, not the graph's)."""

    layout: FieldLayout
    broadcast_labels: tuple[str, ...]

    def __init__(self, default_goal_m: Sequence[float] | None) -> None:
        """``default_goal_m``: the task's fixed goal, or None where each episode draws one
        from its seed (:meth:`episode_goal`)."""
        self._default_goal = None if default_goal_m is None else tuple(map(float, default_goal_m))
        self.goal_m: tuple[float, float] | None = None
        """The goal set with :meth:`set_goal` (None: the task's / the episode's)."""
        self._goal = np.asarray(self._default_goal or (0.0, 0.0), dtype=np.float64)

    # ---- goal -----------------------------------------------------------------------------
    def episode_goal(self, seed: int) -> tuple[float, float]:
        """The goal of episode ``seed`` when the task draws it (override); the fixed goal
        otherwise."""
        return self._default_goal

    def reset(self, seed: int | None) -> None:
        """A new episode ``seed``: its goal, unless an operator set one (:meth:`set_goal`)."""
        if self.goal_m is None and seed is not None and self._default_goal is None:
            self._goal = np.asarray(self.episode_goal(seed), dtype=np.float64)

    def set_goal(self, x_m: float, y_m: float) -> None:
        """Use goal (x, y) [m] from now on instead of the task's."""
        self._goal = np.array([x_m, y_m], dtype=np.float64)
        self.goal_m = (float(x_m), float(y_m))

    @property
    def goal(self) -> np.ndarray:
        """``(2,)`` the goal in use [m]."""
        return self._goal

    # ---- formulas (a task overrides these two) --------------------------------------------
    def broadcast(self, payload: BodyEstimate) -> np.ndarray:
        """``(len(broadcast_labels),)`` b from the payload's estimate."""
        raise NotImplementedError

    def fields(
        self,
        payload: BodyEstimate,
        robots: Sequence[BodyEstimate],
        applied_input: np.ndarray,
        indices: Sequence[int],
    ) -> np.ndarray:
        """``(len(indices), D)`` the fields of robots ``indices`` from their estimates
        ``robots`` (same order) and applied inputs ``(len(indices), 2)``: every robot's (the
        server), or one robot's own (a peer in the peer-to-peer scenario)."""
        raise NotImplementedError

    def build(
        self, bodies: Sequence[BodyEstimate], applied_input: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``b`` and every robot's fields ``(N, D)`` from ``bodies`` (payload first)."""
        payload, robots = bodies[0], list(bodies[1:])
        fields = self.fields(payload, robots, np.asarray(applied_input), range(len(robots)))
        return self.broadcast(payload), fields


__all__ = [
    "COMMAND_KINDS",
    "BodyEstimate",
    "CommandSpec",
    "SnapshotBuilder",
    "TaskWorld",
    "body_names",
]
