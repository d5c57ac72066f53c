"""Pushing: three unicycle robots push a square payload; robot 1 fails (paper V-B).

With the config's ``randomization`` section on (issue 9), each episode draws from its seed
which robot fails and when, the goal, the payload's mass and friction, each robot's drive
limits and start (:func:`et_core.tasks.pushing.randomization.draw_episode`), and the agents
measure the world with noise and latency and lose field answers; all off, it is the paper's
setting exactly.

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

from typing import NamedTuple

import numpy as np
import torch

from et_core.geometry import to_frame
from et_core.physics import integrate_payload
from et_core.seeding import episode_generator
from et_core.tasks.base import TaskEnv
from et_core.tasks.pushing.config import PushingConfig
from et_core.tasks.pushing.fields import BROADCAST_LABELS, FIELD_LAYOUT, broadcast_of, fields_of
from et_core.tasks.pushing.physics import circle_circle_forces, circle_square_contact, robot_drive
from et_core.tasks.pushing.randomization import (
    EpisodeDraw,
    answer_losses,
    draw_episode,
    failure_step_of,
    pose_noise,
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

    field_layout = FIELD_LAYOUT
    broadcast_labels = BROADCAST_LABELS

    def __init__(
        self, config: PushingConfig, batch_size: int, compile: bool = False, **kwargs
    ) -> None:
        super().__init__(config, batch_size, **kwargs)
        self.config: PushingConfig = config
        failure = config.failure
        dr = config.randomization
        fixed_failure = not (dr.failure_probabilities or dr.failure_time_range_s)
        self.failure_step = (
            failure_step_of(failure.time_s, config.timing.control_period_s)
            if failure.enabled and fixed_failure
            else None
        )
        """First control step whose applied input is zero for the failed robot, when every
        episode shares it (None: no failure, or drawn per episode: see ``draws``)."""
        self.draws: list[EpisodeDraw] = []
        """Each episode's hidden parameters (:func:`draw_episode`), set by ``reset``."""
        self._measuring = dr.measurement_randomized
        self._loses_answers = dr.answer_loss_probability > 0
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
        self.draws = [draw_episode(cfg, seed) for seed in seeds]
        draws = self.draws
        b, n = self.batch_size, self.num_agents
        kw = {"device": self.device, "dtype": self.dtype}
        self.position = torch.tensor(cfg.episode.payload_position_m, **kw).repeat(b, 1)
        self.velocity = torch.zeros(b, 2, **kw)
        self.yaw = torch.tensor(yaws, device=self.device, dtype=torch.float64).to(self.dtype)
        self.yaw_rate = torch.zeros(b, **kw)
        self.robot_position = torch.tensor([d.robot_positions_m for d in draws], **kw)
        self.robot_velocity = torch.zeros(b, n, 2, **kw)
        self.robot_yaw = torch.tensor([d.robot_yaws_rad for d in draws], **kw)
        self.robot_yaw_rate = torch.zeros(b, n, **kw)
        self._goal_world = torch.tensor([d.goal_m for d in draws], **kw)
        # Failure: robot index (-1 none) and first step, per episode.
        self._failed_robot = torch.tensor([d.failed_robot for d in draws], device=self.device)
        self._failure_steps = torch.tensor([d.failure_step for d in draws], device=self.device)
        self._robot_index = torch.arange(n, device=self.device)
        self._set_physical_parameters(draws)
        if self._measuring:
            self._latency = torch.tensor([d.latency_steps for d in draws], device=self.device)
            self._history = [self.physics_state()]
            self._noise = torch.tensor(np.stack([pose_noise(cfg, s) for s in seeds]), **kw)
        if self._loses_answers:
            self._lost = torch.tensor(
                np.stack([answer_losses(cfg, s, self.num_fields) for s in seeds]),
                device=self.device,
            )

    def _set_physical_parameters(self, draws: list[EpisodeDraw]) -> None:
        """Payload mass/inertia/friction and robot drive limits of each episode: the config's
        floats when no episode scales them (the paper's setting, bit for bit), else tensors
        shaped to broadcast in :meth:`_substep`."""
        cfg = self.config
        kw = {"device": self.device, "dtype": self.dtype}

        def per_episode(scales: list, nominal: float, shape: tuple[int, ...]):
            if all(v == 1.0 for v in np.ravel(scales)):
                return nominal
            return torch.tensor(scales, **kw).reshape(shape) * nominal

        b, n = self.batch_size, self.num_agents
        mass = [d.payload_mass_scale for d in draws]
        friction = [d.payload_friction_scale for d in draws]
        drive = [d.drive_force_scale for d in draws]
        self._payload_mass = per_episode(mass, cfg.payload.mass_kg, (b, 1))
        self._payload_inertia = per_episode(mass, cfg.payload.inertia_kgm2, (b,))
        self._friction = per_episode(friction, cfg.payload.friction_coefficient, (b, 1))
        self._rotational_friction = per_episode(friction, cfg.payload.rotational_friction_nms, (b,))
        self._drive_force = per_episode(drive, cfg.robots.drive_force_n, (b, n))
        self._drive_torque = per_episode(drive, cfg.robots.drive_torque_nm, (b, n))

    def applied_input(self, u: torch.Tensor) -> torch.Tensor:
        failed = (self._robot_index == self._failed_robot[:, None]) & (
            self.step_count >= self._failure_steps[:, None]
        )  # (B, N)
        if not bool(failed.any()):
            return u
        return torch.where(failed.unsqueeze(-1), torch.zeros_like(u), u)

    def _deliver(self, requested: torch.Tensor, step: int) -> torch.Tensor:
        if not self._loses_answers:
            return requested
        return requested & ~self._lost[:, min(step, self._lost.shape[1] - 1)]

    def _advance(self, u: torch.Tensor) -> None:
        self.set_physics_state(self._advance_fn(self.physics_state(), u))
        if self._measuring:
            keep = self.config.randomization.pose_latency_steps[1] + 1
            self._history = [*self._history, self.physics_state()][-keep:]

    def measured_state(self) -> PushingState:
        """What the agents measure now: the state ``latency`` steps ago (per episode), its
        poses with this step's noise, its velocities with the noise's finite difference."""
        if not self._measuring:
            return self.physics_state()
        history = self._history
        ages = torch.clamp(self._latency, max=len(history) - 1)  # (B,)
        index = len(history) - 1 - ages
        batch = torch.arange(self.batch_size, device=self.device)
        delayed = PushingState(*(torch.stack(parts)[index, batch] for parts in zip(*history)))
        step = min(self.step_count, self._noise.shape[1] - 1)
        now = self._noise[:, step]  # (B, 1 + N, 3)
        before = self._noise[:, max(step - 1, 0)]
        rate = (now - before) / self.config.timing.control_period_s
        return PushingState(
            delayed.position + now[:, 0, :2],
            delayed.velocity + rate[:, 0, :2],
            delayed.yaw + now[:, 0, 2],
            delayed.yaw_rate + rate[:, 0, 2],
            delayed.robot_position + now[:, 1:, :2],
            delayed.robot_velocity + rate[:, 1:, :2],
            delayed.robot_yaw + now[:, 1:, 2],
            delayed.robot_yaw_rate + rate[:, 1:, 2],
        )

    def measured_signals(self) -> tuple[torch.Tensor, torch.Tensor]:
        measured = self.measured_state()
        return self.broadcast(measured), self.agent_fields(measured)

    def failed_robots(self) -> torch.Tensor:
        """``(B,)`` the robot that fails in each episode (-1: none)."""
        return self._failed_robot

    def physics_state(self) -> PushingState:
        """The integrated state, as one tuple of tensors (the attributes of the same names)."""
        return PushingState(*(getattr(self, name) for name in PushingState._fields))

    def set_physics_state(self, state: PushingState) -> None:
        for name, value in zip(PushingState._fields, state, strict=True):
            setattr(self, name, value)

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
            force_limit=self._drive_force,
            torque_limit=self._drive_torque,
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
            mass=self._payload_mass,
            inertia=self._payload_inertia,
            friction_coefficient=self._friction,
            rotational_friction=self._rotational_friction,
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

    def broadcast(self, state: PushingState | None = None) -> torch.Tensor:
        """``(B, 8)`` b of ``state`` (the integrated state by default)."""
        st = self.physics_state() if state is None else state
        return broadcast_of(st.position, st.velocity, st.yaw, st.yaw_rate, self._goal_world, torch)

    def agent_fields(self, state: PushingState | None = None) -> torch.Tensor:
        """``(B, N, 8)`` each robot's fields of ``state`` (the integrated state by default);
        the applied inputs are always the current ones (a robot knows what it applied)."""
        st = self.physics_state() if state is None else state
        return fields_of(
            st.position,
            st.yaw,
            st.robot_position,
            st.robot_velocity,
            st.robot_yaw,
            st.robot_yaw_rate,
            self.last_input,
            torch,
        )

    def payload_position(self) -> torch.Tensor:
        return self.position

    def goal(self) -> torch.Tensor:
        return self._goal_world.expand(self.batch_size, 2)

    def set_goal(self, x_m: float, y_m: float) -> None:
        """Use goal (x, y) [m] in every episode from now on."""
        self._goal_world = torch.tensor([[x_m, y_m]], device=self.device, dtype=self.dtype).expand(
            self.batch_size, 2
        )
