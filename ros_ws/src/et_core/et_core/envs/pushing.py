"""Pushing: three unicycle robots push a square payload; robot 1 fails (paper V-B).

Robots are dynamic discs. Each tracks its command ``u = [u_v, u_omega]`` with a bounded wheel
force: the wheels supply whatever force makes the forward velocity equal ``u_v`` and the lateral
velocity zero (no side slip) at the end of the substep, after the contact forces, clamped to
``drive_force_n`` along and across the heading; the yaw rate likewise with ``drive_torque_nm``.
So a robot moves exactly as commanded until it pushes harder than its wheels allow. Contacts are
penalty springs (payload-robot and robot-robot). A failed robot's applied input is zero: it
brakes with its full wheel force and stays an obstacle.

Communicated fields (L = 6, D = 8), payload frame: position (2) relative to the payload centre,
velocity (2, the robot's world velocity rotated into the payload frame), yaw relative to the
payload, angular velocity, applied u_v, applied u_omega.
Broadcast b = [x (2), v (2), theta, omega, x*^B (2, goal relative to the payload, payload frame)].
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch

from et_core.config import PushingConfig
from et_core.envs.base import TaskEnv, episode_generator
from et_core.geometry import to_frame, wrap_angle
from et_core.layout import FieldLayout
from et_core.physics import (
    circle_circle_forces,
    circle_square_contact,
    integrate_payload,
    robot_drive,
)


class PushingState(NamedTuple):
    """Integrated state of B pushing episodes (world frame, SI units)."""

    position: torch.Tensor
    """``(B, 2)`` payload centre [m]."""
    velocity: torch.Tensor
    """``(B, 2)`` payload velocity [m/s]."""
    yaw: torch.Tensor
    """``(B,)`` payload yaw [rad] (not wrapped)."""
    yaw_rate: torch.Tensor
    """``(B,)`` payload angular velocity [rad/s]."""
    robot_position: torch.Tensor
    """``(B, N, 2)`` robot centres [m]."""
    robot_velocity: torch.Tensor
    """``(B, N, 2)`` robot velocities [m/s]."""
    robot_yaw: torch.Tensor
    """``(B, N)`` robot headings [rad] (not wrapped)."""
    robot_yaw_rate: torch.Tensor
    """``(B, N)`` robot angular velocities [rad/s]."""


class PushingEnv(TaskEnv):
    """B parallel pushing episodes."""

    field_layout = FieldLayout(
        names=("position", "velocity", "yaw", "angular_velocity", "u_v", "u_omega"),
        sizes=(2, 2, 1, 1, 1, 1),
    )
    broadcast_labels = ("x", "y", "vx", "vy", "theta", "omega", "goal_x_b", "goal_y_b")

    def __init__(
        self, config: PushingConfig, batch_size: int, compile: bool = False, **kwargs
    ) -> None:
        super().__init__(config, batch_size, **kwargs)
        self.config: PushingConfig = config
        failure = config.failure
        steps_before_failure = math.ceil(failure.time_s / config.timing.control_period_s - 1e-9)
        self.failure_step = steps_before_failure if failure.enabled else None
        """First control step whose applied input is zero for the failed robot (None: never)."""
        self._goal_world = torch.tensor(config.episode.goal_m, device=self.device, dtype=self.dtype)
        # torch.compile fuses the ~400 small tensor ops of a control period into a few loops
        # (about 2.5x faster at large B on CPU); it costs about a minute of compilation.
        self._advance_fn = (
            torch.compile(self._advance_pure, dynamic=False) if compile else (self._advance_pure)
        )

    def control_bounds(self) -> tuple[torch.Tensor, torch.Tensor]:
        robots = self.config.robots
        # float64: a float32 0.2 is 0.2000000030, and clamping to it would differ from the
        # graph's exact 0.2 m/s at every saturated command.
        high = torch.tensor([robots.max_speed_mps, robots.max_turn_rate_radps], dtype=torch.float64)
        return -high, high

    def _reset_physics(self, seeds: list[int]) -> None:
        cfg = self.config
        yaws = [
            episode_generator(seed, stream=2).uniform(
                -cfg.episode.initial_yaw_half_range_rad, cfg.episode.initial_yaw_half_range_rad
            )
            for seed in seeds
        ]
        b, n = self.batch_size, self.num_agents
        kw = {"device": self.device, "dtype": self.dtype}
        self.position = torch.tensor(cfg.episode.payload_position_m, **kw).repeat(b, 1)
        self.velocity = torch.zeros(b, 2, **kw)
        self.yaw = torch.tensor(yaws, device=self.device, dtype=torch.float64).to(self.dtype)
        self.yaw_rate = torch.zeros(b, **kw)
        self.robot_position = torch.tensor(cfg.robots.initial_positions_m, **kw).repeat(b, 1, 1)
        self.robot_velocity = torch.zeros(b, n, 2, **kw)
        self.robot_yaw = torch.tensor(cfg.robots.initial_yaws_rad, **kw).repeat(b, 1)
        self.robot_yaw_rate = torch.zeros(b, n, **kw)

    def applied_input(self, u: torch.Tensor) -> torch.Tensor:
        if self.failure_step is None or self.step_count < self.failure_step:
            return u
        u = u.clone()
        u[:, self.config.failure.robot] = 0.0
        return u

    def physics_state(self) -> PushingState:
        """The integrated state, as one tuple of tensors."""
        return PushingState(
            self.position,
            self.velocity,
            self.yaw,
            self.yaw_rate,
            self.robot_position,
            self.robot_velocity,
            self.robot_yaw,
            self.robot_yaw_rate,
        )

    def set_physics_state(self, state: PushingState) -> None:
        (
            self.position,
            self.velocity,
            self.yaw,
            self.yaw_rate,
            self.robot_position,
            self.robot_velocity,
            self.robot_yaw,
            self.robot_yaw_rate,
        ) = state

    def _advance(self, u: torch.Tensor) -> None:
        self.set_physics_state(self._advance_fn(self.physics_state(), u))

    def _advance_pure(self, state: PushingState, u: torch.Tensor) -> PushingState:
        """One control period (``substeps`` integration steps) as a pure function of tensors,
        so that ``torch.compile`` can fuse it."""
        dt = self.config.timing.dynamics_dt_s
        for _ in range(self.config.timing.substeps):
            state = self._substep(state, u, dt)
        return state

    def contact_forces(
        self, state: PushingState | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Contact forces: on each robot ``(B, N, 2)`` (world) [N], and the payload's total
        force ``(B, 2)`` [N] and torque ``(B,)`` [N m]; of the current state by default."""
        s_ = self.physics_state() if state is None else state
        cfg = self.config
        c, s = torch.cos(s_.yaw)[:, None], torch.sin(s_.yaw)[:, None]
        rel = s_.robot_position - s_.position.unsqueeze(1)
        qx, qy = to_frame(rel[..., 0], rel[..., 1], c, s)
        fbx, fby, torque = circle_square_contact(
            qx,
            qy,
            cfg.payload.side_m / 2,
            cfg.robots.radius_m,
            cfg.contacts.payload_robot_stiffness_npm,
        )
        on_robots = torch.stack([c * fbx - s * fby, s * fbx + c * fby], dim=-1)
        payload_force = -on_robots.sum(dim=1)
        payload_torque = torque.sum(dim=1)
        on_robots = on_robots + circle_circle_forces(
            s_.robot_position, cfg.robots.radius_m, cfg.contacts.robot_robot_stiffness_npm
        )
        return on_robots, payload_force, payload_torque

    def _substep(self, state: PushingState, u: torch.Tensor, dt: float) -> PushingState:
        cfg = self.config
        robots = cfg.robots
        contact, payload_force, payload_torque = self.contact_forces(state)

        # Robots: wheels supply what tracks the command, within their force limit.
        drive, torque = robot_drive(
            state.robot_yaw,
            state.robot_velocity,
            state.robot_yaw_rate,
            contact,
            u,
            mass=robots.mass_kg,
            inertia=robots.inertia_kgm2,
            force_limit=robots.drive_force_n,
            torque_limit=robots.drive_torque_nm,
            dt=dt,
        )
        robot_velocity = state.robot_velocity + (contact + drive) * (dt / robots.mass_kg)
        robot_position = state.robot_position + robot_velocity * dt
        robot_yaw_rate = state.robot_yaw_rate + torque * (dt / robots.inertia_kgm2)
        robot_yaw = state.robot_yaw + robot_yaw_rate * dt

        position, velocity, yaw, yaw_rate = integrate_payload(
            state.position,
            state.velocity,
            state.yaw,
            state.yaw_rate,
            payload_force,
            payload_torque,
            mass=cfg.payload.mass_kg,
            inertia=cfg.payload.inertia_kgm2,
            friction_coefficient=cfg.payload.friction_coefficient,
            rotational_friction=cfg.payload.rotational_friction_nms,
            gravity=cfg.gravity_mps2,
            dt=dt,
        )
        return PushingState(
            position,
            velocity,
            yaw,
            yaw_rate,
            robot_position,
            robot_velocity,
            robot_yaw,
            robot_yaw_rate,
        )

    def broadcast(self) -> torch.Tensor:
        c, s = torch.cos(self.yaw), torch.sin(self.yaw)
        to_goal = self._goal_world - self.position
        gx, gy = to_frame(to_goal[:, 0], to_goal[:, 1], c, s)
        return torch.stack(
            [
                self.position[:, 0],
                self.position[:, 1],
                self.velocity[:, 0],
                self.velocity[:, 1],
                wrap_angle(self.yaw),
                self.yaw_rate,
                gx,
                gy,
            ],
            dim=1,
        )

    def agent_fields(self) -> torch.Tensor:
        c, s = torch.cos(self.yaw)[:, None], torch.sin(self.yaw)[:, None]
        rel = self.robot_position - self.position.unsqueeze(1)
        px, py = to_frame(rel[..., 0], rel[..., 1], c, s)
        vx, vy = to_frame(self.robot_velocity[..., 0], self.robot_velocity[..., 1], c, s)
        yaw = wrap_angle(self.robot_yaw - self.yaw[:, None])
        return torch.stack(
            [
                px,
                py,
                vx,
                vy,
                yaw,
                self.robot_yaw_rate,
                self.last_input[..., 0],
                self.last_input[..., 1],
            ],
            dim=-1,
        )

    def payload_position(self) -> torch.Tensor:
        return self.position

    def goal(self) -> torch.Tensor:
        return self._goal_world.expand(self.batch_size, 2)
