"""Transport: point agents rigidly attached to a square payload (paper V-A).

Each agent i applies a world-frame force ``u_i = [f_x, f_y]`` [N] at its attachment point on the
payload's edge. The payload is a rigid body with Coulomb translational friction and viscous
rotational friction (see ``PayloadConfig``); the agents are massless. Communicated fields
(L = 3, D = 6): agent position (2), agent velocity (2), applied force (2), all world frame.
Broadcast b = [x (2), v (2), theta, omega, x* (2)].
"""

from __future__ import annotations

import math

import torch

from et_core.geometry import wrap_angle
from et_core.layout import FieldLayout
from et_core.physics import integrate_payload
from et_core.seeding import episode_generator
from et_core.tasks.base import TaskEnv
from et_core.tasks.transport.config import TransportConfig


def attachment_points(num_agents: int, side_m: float) -> torch.Tensor:
    """``(N, 2)`` attachment points in the payload frame [m]: rays at angles 2*pi*k/N from the
    centre, cut at the square's edge (N = 4 gives the four edge midpoints)."""
    half = side_m / 2
    points = []
    for k in range(num_agents):
        angle = 2 * math.pi * k / num_agents
        c, s = math.cos(angle), math.sin(angle)
        scale = half / max(abs(c), abs(s))
        points.append((scale * c, scale * s))
    return torch.tensor(points, dtype=torch.float64)


class TransportEnv(TaskEnv):
    """B parallel transport episodes."""

    field_layout = FieldLayout(names=("position", "velocity", "force"), sizes=(2, 2, 2))
    broadcast_labels = ("x", "y", "vx", "vy", "theta", "omega", "goal_x", "goal_y")

    def __init__(self, config: TransportConfig, batch_size: int, **kwargs) -> None:
        super().__init__(config, batch_size, **kwargs)
        self.config: TransportConfig = config
        self.attach = attachment_points(config.agents.count, config.payload.side_m).to(
            self.device, self.dtype
        )

    def control_bounds(self) -> tuple[torch.Tensor, torch.Tensor]:
        bound = self.config.agents.force_bound_n
        high = torch.tensor([bound, bound], dtype=torch.float64)
        return -high, high

    def _reset_physics(self, seeds: list[int]) -> None:
        episode = self.config.episode
        draws = []
        for seed in seeds:
            rng = episode_generator(seed, stream=1)
            goal = rng.uniform(-episode.goal_half_width_m, episode.goal_half_width_m, size=2)
            yaw = rng.uniform(
                -episode.initial_yaw_half_range_rad, episode.initial_yaw_half_range_rad
            )
            draws.append((goal[0], goal[1], yaw))
        draws_t = torch.tensor(draws, device=self.device, dtype=torch.float64).to(self.dtype)
        zeros = torch.zeros(self.batch_size, device=self.device, dtype=self.dtype)
        self.goal_position = draws_t[:, :2].contiguous()
        self.position = torch.zeros(self.batch_size, 2, device=self.device, dtype=self.dtype)
        self.velocity = torch.zeros_like(self.position)
        self.yaw = draws_t[:, 2].contiguous()
        self.yaw_rate = zeros.clone()

    def _lever_arms(self) -> torch.Tensor:
        """``(B, N, 2)`` attachment points relative to the centre, world frame."""
        c, s = torch.cos(self.yaw)[:, None], torch.sin(self.yaw)[:, None]
        ax, ay = self.attach[:, 0], self.attach[:, 1]
        return torch.stack([c * ax - s * ay, s * ax + c * ay], dim=-1)

    def _advance(self, u: torch.Tensor) -> None:
        payload = self.config.payload
        arms = self._lever_arms()
        force = u.sum(dim=1)
        torque = (arms[..., 0] * u[..., 1] - arms[..., 1] * u[..., 0]).sum(dim=1)
        dt = self.config.timing.dynamics_dt_s
        for _ in range(self.config.timing.substeps):
            self.position, self.velocity, self.yaw, self.yaw_rate = integrate_payload(
                self.position,
                self.velocity,
                self.yaw,
                self.yaw_rate,
                force,
                torque,
                mass=payload.mass_kg,
                inertia=payload.inertia_kgm2,
                friction_coefficient=payload.friction_coefficient,
                rotational_friction=payload.rotational_friction_nms,
                gravity=self.config.gravity_mps2,
                dt=dt,
            )

    def agent_positions(self) -> torch.Tensor:
        """``(B, N, 2)`` agent positions, world frame [m]."""
        return self.position.unsqueeze(1) + self._lever_arms()

    def agent_velocities(self) -> torch.Tensor:
        """``(B, N, 2)`` agent velocities v + omega x r, world frame [m/s]."""
        arms = self._lever_arms()
        w = self.yaw_rate[:, None]
        spin = torch.stack([-w * arms[..., 1], w * arms[..., 0]], dim=-1)
        return self.velocity.unsqueeze(1) + spin

    def broadcast(self) -> torch.Tensor:
        return torch.cat(
            [
                self.position,
                self.velocity,
                wrap_angle(self.yaw)[:, None],
                self.yaw_rate[:, None],
                self.goal_position,
            ],
            dim=1,
        )

    def agent_fields(self) -> torch.Tensor:
        return torch.cat([self.agent_positions(), self.agent_velocities(), self.last_input], dim=-1)

    def payload_position(self) -> torch.Tensor:
        return self.position

    def goal(self) -> torch.Tensor:
        return self.goal_position
