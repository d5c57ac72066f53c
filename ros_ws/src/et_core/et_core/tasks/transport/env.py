"""Transport: point agents rigidly attached to a square payload (paper V-A).

Each agent i applies a world-frame force ``u_i = [f_x, f_y]`` [N] at its attachment point on the
payload's edge. The payload is a rigid body with Coulomb translational friction and viscous
rotational friction (see ``PayloadConfig``); the agents are massless. Communicated fields
(L = 3, D = 6): agent position (2), agent velocity (2), applied force (2), all world frame.
Broadcast b = [x (2), v (2), theta, omega, x* (2)].
"""

from __future__ import annotations

import torch

from et_core.physics import integrate_payload
from et_core.tasks.base import TaskEnv
from et_core.tasks.transport.config import TransportConfig
from et_core.tasks.transport.episode import attachment_points, draw_episode
from et_core.tasks.transport.fields import (
    BROADCAST_LABELS,
    FIELD_LAYOUT,
    broadcast_of,
    fields_of,
    lever_arms,
)


class TransportEnv(TaskEnv):
    """B parallel transport episodes."""

    field_layout = FIELD_LAYOUT
    broadcast_labels = BROADCAST_LABELS

    def __init__(self, config: TransportConfig, batch_size: int, **kwargs) -> None:
        super().__init__(config, batch_size, **kwargs)
        self.config: TransportConfig = config
        self.attach = torch.tensor(
            attachment_points(config.agents.count, config.payload.side_m), dtype=torch.float64
        ).to(self.device, self.dtype)

    def control_bounds(self) -> tuple[torch.Tensor, torch.Tensor]:
        bound = self.config.agents.force_bound_n
        high = torch.tensor([bound, bound], dtype=torch.float64)
        return -high, high

    def _reset_physics(self, seeds: list[int]) -> None:
        draws = []
        for seed in seeds:
            (goal_x, goal_y), yaw = draw_episode(self.config, seed)
            draws.append((goal_x, goal_y, yaw))
        draws_t = torch.tensor(draws, device=self.device, dtype=torch.float64).to(self.dtype)
        zeros = torch.zeros(self.batch_size, device=self.device, dtype=self.dtype)
        self.goal_position = draws_t[:, :2].contiguous()
        self.position = torch.zeros(self.batch_size, 2, device=self.device, dtype=self.dtype)
        self.velocity = torch.zeros_like(self.position)
        self.yaw = draws_t[:, 2].contiguous()
        self.yaw_rate = zeros.clone()

    def _lever_arms(self) -> torch.Tensor:
        """``(B, N, 2)`` attachment points relative to the centre, world frame."""
        return lever_arms(self.yaw, self.attach, torch)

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

    def broadcast(self) -> torch.Tensor:
        return broadcast_of(
            self.position, self.velocity, self.yaw, self.yaw_rate, self.goal_position, torch
        )

    def agent_fields(self) -> torch.Tensor:
        return fields_of(
            self.position,
            self.velocity,
            self.yaw,
            self.yaw_rate,
            self.attach,
            self.last_input,
            torch,
        )

    def payload_position(self) -> torch.Tensor:
        return self.position

    def goal(self) -> torch.Tensor:
        return self.goal_position
