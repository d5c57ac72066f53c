"""The transport world for the graph's simulator node (a :class:`et_core.tasks.graph.TaskWorld`):
the batched env's own payload step (:func:`et_core.physics.integrate_payload`, float64, one
episode) with the agents rigidly attached at the payload's edge.

The mocap bodies are the payload and each agent's attachment point (``robot_i``: its position,
with the payload's yaw). An agent's force acts at its attachment point; the net force and torque
are taken at the start of each control period and held over its dynamics steps, as the batched
env holds them.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from et_core.physics import integrate_payload
from et_core.tasks.transport.config import TransportConfig
from et_core.tasks.transport.episode import attachment_points, draw_episode
from et_core.tasks.transport.fields import lever_arms


class TransportWorld:
    """One transport episode: ``reset(seed)``, ``step(u)`` per dynamics step."""

    def __init__(self, config: TransportConfig, contact_model: str = "spring") -> None:
        """``contact_model``: accepted for the simulator node's sake; transport has no
        contacts (the agents are attached)."""
        self.config = config
        self.dt = config.timing.dynamics_dt_s
        n = config.num_agents
        self.attach = torch.tensor(attachment_points(n, config.payload.side_m), dtype=torch.float64)
        self.applied_input = np.zeros((n, 2))
        self.goal_m: tuple[float, float] = (0.0, 0.0)
        """The payload's goal [m]: the episode's draw from its seed, as offline."""
        self._substep = 0
        self._force = self._torque = None

    def reset(self, seed: int) -> None:
        goal, yaw = draw_episode(self.config, seed)
        self.goal_m = goal
        self.position = torch.zeros(1, 2, dtype=torch.float64)
        self.velocity = torch.zeros(1, 2, dtype=torch.float64)
        self.yaw = torch.tensor([yaw], dtype=torch.float64)
        self.yaw_rate = torch.zeros(1, dtype=torch.float64)
        self.applied_input = np.zeros((self.config.num_agents, 2))
        self._substep = 0

    def step(self, u: np.ndarray) -> None:
        """Advance one dynamics step with applied forces ``u (N, 2)`` [N] (world frame)."""
        payload, timing = self.config.payload, self.config.timing
        u_t = torch.from_numpy(np.asarray(u, dtype=np.float64))[None]
        if self._substep % timing.substeps == 0:
            arms = lever_arms(self.yaw, self.attach, torch)
            self._force = u_t.sum(dim=1)
            self._torque = (arms[..., 0] * u_t[..., 1] - arms[..., 1] * u_t[..., 0]).sum(dim=1)
        self.position, self.velocity, self.yaw, self.yaw_rate = integrate_payload(
            self.position,
            self.velocity,
            self.yaw,
            self.yaw_rate,
            self._force,
            self._torque,
            mass=payload.mass_kg,
            inertia=payload.inertia_kgm2,
            friction_coefficient=payload.friction_coefficient,
            rotational_friction=payload.rotational_friction_nms,
            gravity=self.config.gravity_mps2,
            dt=self.dt,
        )
        self._substep += 1
        self.applied_input = np.asarray(u, dtype=np.float64).copy()

    def poses(self) -> dict[str, tuple[float, float, float]]:
        """``payload`` and every agent's attachment point ``robot_i``, with the payload's yaw."""
        x, y = (float(v) for v in self.position[0])
        yaw = float(self.yaw[0])
        out = {"payload": (x, y, yaw)}
        arms = lever_arms(self.yaw, self.attach, torch)[0]
        for index, (ax, ay) in enumerate(arms.tolist()):
            out[f"robot_{index}"] = (x + ax, y + ay, yaw)
        return out

    def failure(self) -> tuple[int, int] | None:
        """Transport has no actuator failure."""
        return None

    def control_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` of ``u_i = [f_x N, f_y N]``."""
        bound = self.config.agents.force_bound_n
        return np.array([-bound, -bound]), np.array([bound, bound])

    def distance_to_goal(self) -> float:
        x, y = (float(v) for v in self.position[0])
        return math.hypot(self.goal_m[0] - x, self.goal_m[1] - y)


__all__ = ["TransportWorld"]
