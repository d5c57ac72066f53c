"""The pushing world in pymunk for the graph's simulator node (a
:class:`et_core.tasks.graph.TaskWorld`), built from the same task config as the batched simulator.

Fixed time step ``dynamics_dt_s``. Floor friction follows pymunk's ``tank.py`` recipe: a
``PivotJoint`` to the static body with ``max_bias = 0`` and ``max_force = mu * m * g`` removes
up to the Coulomb impulse from the payload's velocity each step (never reversing it). Rotational
floor friction is viscous (``-c * omega``) and integrated exactly in the payload's velocity
function, as in the batched simulator (explicit Euler is unstable at c dt / I = 58).

Contacts: ``"spring"`` (default) uses the paper's penalty springs computed by
:mod:`et_core.tasks.pushing.physics` and applied as forces, so this world integrates the same
model as :class:`et_core.tasks.pushing.env.PushingEnv`; ``"rigid"`` uses pymunk's own collision
shapes instead. Robots track their command with bounded wheel forces exactly as in the batched
simulator.

With the config's domain randomization, each episode's robot starts, payload mass and
friction and drive limits are drawn from its seed by
:func:`et_core.tasks.pushing.randomization.draw_episode`, as in the batched simulator. The goal
is not: in the graph it is the operator's (the task's, or ``SetGoal``), as on real robots.
Offline, :func:`et_core.tasks.pushing.randomization.world_randomization_only` is this setting
(``python -m et_core.evaluate POLICY --graph-setting``).
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import torch

from et_core.seeding import episode_generator
from et_core.tasks.pushing.config import PushingConfig
from et_core.tasks.pushing.estimate import WorldEstimate
from et_core.tasks.pushing.physics import circle_circle_forces, circle_square_contact, robot_drive
from et_core.tasks.pushing.randomization import NO_FAILURE, EpisodeDraw, draw_episode

CONTACT_MODELS = ("spring", "rigid")


def _collision_force(body: pymunk.Body, dt: float) -> np.ndarray:
    """Mean force [N] the collisions of the last step exerted on ``body``."""
    total = np.zeros(2)

    def add(arbiter: pymunk.Arbiter) -> None:
        impulse = np.array(arbiter.total_impulse)
        # total_impulse acts on the arbiter's first body; the second feels the opposite.
        total[:] += impulse if arbiter.bodies[0] is body else -impulse

    body.each_arbiter(add)
    return total / dt


def _keep_position(body: pymunk.Body, dt: float) -> None:
    """Position function that leaves the pose alone: :meth:`PushingWorld.step` integrates it."""


class PushingWorld:
    """One pushing episode in pymunk: ``reset(seed)``, ``step(u)`` per dynamics step."""

    def __init__(self, config: PushingConfig, contact_model: str = "spring") -> None:
        if contact_model not in CONTACT_MODELS:
            raise ValueError(
                f"contact_model must be one of {CONTACT_MODELS}, got {contact_model!r}"
            )
        self.config = config
        self.contact_model = contact_model
        self.dt = config.timing.dynamics_dt_s
        self.time_s = 0.0
        self.applied_input = np.zeros((config.robots.count, 2))
        self.goal_m: tuple[float, float] = tuple(config.episode.goal_m)
        """The payload's goal [m]; the task's unless set otherwise."""
        self.draw: EpisodeDraw | None = None
        """This episode's hidden parameters (robot starts, physics scales, failure); None
        before the first :meth:`reset`."""

    # ---- construction ---------------------------------------------------------------------
    def reset(self, seed: int) -> None:
        """Build the world for episode ``seed`` (the same initial state as the batched env)."""
        cfg = self.config
        yaw = episode_generator(seed, stream=2).uniform(
            -cfg.episode.initial_yaw_half_range_rad, cfg.episode.initial_yaw_half_range_rad
        )
        self.draw = draw = draw_episode(cfg, seed)
        mass = cfg.payload.mass_kg * draw.payload_mass_scale
        self._inertia = cfg.payload.inertia_kgm2 * draw.payload_mass_scale
        self._rotational_friction = (
            cfg.payload.rotational_friction_nms * draw.payload_friction_scale
        )
        self._drive_scale = np.array(draw.drive_force_scale)
        self.space = pymunk.Space()
        self.space.iterations = 20
        # pymunk's default slop (0.1) is in screen units; here units are metres.
        self.space.collision_slop = 0.001
        payload = cfg.payload
        self.payload = pymunk.Body(mass, self._inertia)
        self.payload.position = tuple(cfg.episode.payload_position_m)
        self.payload.angle = float(yaw)
        self.payload.velocity_func = self._payload_velocity
        if self.contact_model == "spring":
            self.payload.position_func = _keep_position
        half = payload.side_m / 2
        box = pymunk.Poly(
            self.payload, [(-half, -half), (half, -half), (half, half), (-half, half)]
        )
        self.space.add(self.payload, box)
        self._add_floor_friction(
            self.payload, payload.friction_coefficient * draw.payload_friction_scale * mass
        )
        self.robots: list[pymunk.Body] = []
        shapes = [box]
        for position, heading in zip(draw.robot_positions_m, draw.robot_yaws_rad):
            body = pymunk.Body(cfg.robots.mass_kg, cfg.robots.inertia_kgm2)
            body.position, body.angle = tuple(position), float(heading)
            if self.contact_model == "spring":
                body.position_func = _keep_position
            circle = pymunk.Circle(body, cfg.robots.radius_m)
            self.space.add(body, circle)
            self.robots.append(body)
            shapes.append(circle)
        for shape in shapes:
            # Spring contacts are computed by hand: pymunk's collisions are off for them.
            shape.sensor = self.contact_model == "spring"
            shape.friction = 0.0
        self.time_s = 0.0
        self.applied_input = np.zeros((cfg.robots.count, 2))
        self._rigid_contact = np.zeros((cfg.robots.count, 2))

    def _add_floor_friction(self, body: pymunk.Body, coulomb_force_per_g: float) -> None:
        pivot = pymunk.PivotJoint(self.space.static_body, body, (0, 0), (0, 0))
        pivot.max_bias = 0  # a pure velocity constraint: friction, not a spring to the origin
        pivot.max_force = coulomb_force_per_g * self.config.gravity_mps2
        self.space.add(pivot)

    def _payload_velocity(self, body: pymunk.Body, gravity, damping: float, dt: float) -> None:
        omega, torque = (
            body.angular_velocity,
            body.torque,
        )  # read first: update_velocity zeroes them
        pymunk.Body.update_velocity(body, gravity, 1.0, dt)
        c = self._rotational_friction
        if c > 0:
            steady = torque / c
            decay = math.exp(-c * dt / self._inertia)
            body.angular_velocity = steady + (omega - steady) * decay

    # ---- dynamics -------------------------------------------------------------------------
    def _spring_forces(self) -> tuple[np.ndarray, np.ndarray, float]:
        cfg = self.config
        p = self.payload
        rel = np.array(
            [[r.position.x - p.position.x, r.position.y - p.position.y] for r in self.robots]
        )
        c, s = math.cos(p.angle), math.sin(p.angle)
        qx = torch.from_numpy(c * rel[:, 0] + s * rel[:, 1]).unsqueeze(0)
        qy = torch.from_numpy(-s * rel[:, 0] + c * rel[:, 1]).unsqueeze(0)
        fbx, fby, torque = circle_square_contact(
            qx,
            qy,
            cfg.payload.side_m / 2,
            cfg.robots.radius_m,
            cfg.contacts.payload_robot_stiffness_npm,
        )
        fbx, fby = fbx[0].numpy(), fby[0].numpy()
        on_robots = np.stack([c * fbx - s * fby, s * fbx + c * fby], axis=-1)
        payload_force = -on_robots.sum(axis=0)
        positions = torch.tensor(
            [[[r.position.x, r.position.y] for r in self.robots]], dtype=torch.float64
        )
        on_robots = (
            on_robots
            + circle_circle_forces(
                positions, cfg.robots.radius_m, cfg.contacts.robot_robot_stiffness_npm
            )[0].numpy()
        )
        return on_robots, payload_force, float(torque.sum())

    def _drive_force_limits(self, nominal: float) -> float | torch.Tensor:
        """The wheels' limit: the config's float in the paper's setting (bit for bit the
        batched simulator's), else ``(1, N)`` per robot."""
        if np.all(self._drive_scale == 1.0):
            return nominal
        return torch.from_numpy(self._drive_scale * nominal)[None]

    def step(self, u: np.ndarray) -> None:
        """Advance one dynamics step with applied inputs ``u (N, 2)`` = [u_v, u_omega]."""
        robots, dt = self.config.robots, self.dt
        u = np.asarray(u, dtype=np.float64)
        if self.contact_model == "spring":
            contact, payload_force, payload_torque = self._spring_forces()
            self.payload.force = tuple(payload_force)
            self.payload.torque = payload_torque
        else:
            # The wheels compensate last step's collision forces, as they compensate the
            # springs' forces in the spring model.
            contact = self._rigid_contact
        drive, torque = robot_drive(
            torch.tensor([[body.angle for body in self.robots]], dtype=torch.float64),
            torch.tensor([[tuple(body.velocity) for body in self.robots]], dtype=torch.float64),
            torch.tensor([[body.angular_velocity for body in self.robots]], dtype=torch.float64),
            torch.from_numpy(np.asarray(contact, dtype=np.float64))[None],
            torch.from_numpy(u)[None],
            mass=robots.mass_kg,
            inertia=robots.inertia_kgm2,
            force_limit=self._drive_force_limits(robots.drive_force_n),
            torque_limit=self._drive_force_limits(robots.drive_torque_nm),
            dt=dt,
        )
        for index, body in enumerate(self.robots):
            body.force = tuple(contact[index] + drive[0, index].numpy())
            body.torque = float(torque[0, index])
        self.space.step(dt)
        if self.contact_model == "rigid":
            self._rigid_contact = np.array([_collision_force(body, dt) for body in self.robots])
        # Positions are integrated here with the new velocities (semi-implicit Euler, as the
        # batched simulator does); pymunk's own order (positions with the old velocities,
        # then velocities) lags the spring forces a step and makes the stiff contacts ring.
        # (Rigid contacts keep pymunk's order: its overlap correction lives in that step.)
        if self.contact_model == "spring":
            for body in (self.payload, *self.robots):
                body.position = body.position + body.velocity * dt
                body.angle = body.angle + body.angular_velocity * dt
        self.time_s += dt
        self.applied_input = u.copy()

    # ---- read-out -------------------------------------------------------------------------
    def failure(self) -> tuple[int, int] | None:
        """``(robot, first control step)`` of this episode's actuator failure, or None."""
        draw = self.draw
        if draw is None or draw.failed_robot == NO_FAILURE:
            return None
        return draw.failed_robot, draw.failure_step

    def control_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` of ``u_i = [u_v m/s, u_omega rad/s]``."""
        robots = self.config.robots
        high = np.array([robots.max_speed_mps, robots.max_turn_rate_radps])
        return -high, high

    def poses(self) -> dict[str, tuple[float, float, float]]:
        """Every body's ``(x, y, yaw)``: ``payload``, ``robot_0`` ... (world frame)."""
        out = {"payload": (self.payload.position.x, self.payload.position.y, self.payload.angle)}
        for index, body in enumerate(self.robots):
            out[f"robot_{index}"] = (body.position.x, body.position.y, body.angle)
        return out

    def true_state(self) -> WorldEstimate:
        """The exact state (for ground-truth metrics and parity checks)."""
        p = self.payload
        return WorldEstimate(
            payload_xy=np.array(p.position),
            payload_yaw=p.angle,
            payload_velocity=np.array(p.velocity),
            payload_yaw_rate=p.angular_velocity,
            robot_xy=np.array([r.position for r in self.robots]),
            robot_yaw=np.array([r.angle for r in self.robots]),
            robot_velocity=np.array([r.velocity for r in self.robots]),
            robot_yaw_rate=np.array([r.angular_velocity for r in self.robots]),
            applied_input=self.applied_input.copy(),
        )

    def distance_to_goal(self) -> float:
        goal = self.goal_m
        return math.hypot(goal[0] - self.payload.position.x, goal[1] - self.payload.position.y)
