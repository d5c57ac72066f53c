"""Domain randomization of the pushing task: what one episode's seed draws (numpy only).

The batched simulator (:class:`et_core.tasks.pushing.env.PushingEnv`), the graph's pymunk world and
the robustness suite all take an episode's hidden parameters from :func:`draw_episode`, so an
episode is the same whatever the batch, its index in it, or the process that simulates it.
Each quantity has its own random stream of the episode's generator, so turning one
randomization on never changes what another draws (and the paper's setting draws nothing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from et_core.seeding import episode_generator
from et_core.tasks.pushing.config import PushingConfig

# Pushing's streams of ``episode_generator(seed, stream)``: 2 is the payload yaw (the env's).
_STREAM_FAILURE = 3
_STREAM_GOAL = 4
_STREAM_PHYSICS = 5
_STREAM_START = 6
_STREAM_LATENCY = 7
_STREAM_NOISE = 8
_STREAM_LOSS = 9
_STREAM_FAILURE_TIME = 10
_STREAM_NOISE_SCALE = 11

NO_FAILURE = -1
"""``EpisodeDraw.failed_robot`` of an episode in which no robot fails."""


def failure_step_of(time_s: float, control_period_s: float) -> int:
    """First control step whose start is at or after ``time_s`` (the failure's first step)."""
    return math.ceil(time_s / control_period_s - 1e-9)


@dataclass(frozen=True)
class EpisodeDraw:
    """The hidden parameters of one pushing episode (world frame, SI units)."""

    failed_robot: int
    """Index of the robot whose applied input is zero from ``failure_step`` on, or -1."""
    failure_step: int
    """First control step of the failure (meaningless when ``failed_robot`` is -1)."""
    goal_m: tuple[float, float]
    """The payload's goal x* [m]."""
    payload_mass_scale: float
    """Factor on the payload's mass and inertia."""
    payload_friction_scale: float
    """Factor on the payload's two floor friction coefficients."""
    drive_force_scale: tuple[float, ...]
    """``(N,)`` factor on each robot's wheel force and torque limits."""
    robot_positions_m: tuple[tuple[float, float], ...]
    """``(N, 2)`` initial robot positions [m]."""
    robot_yaws_rad: tuple[float, ...]
    """``(N,)`` initial robot headings [rad]."""
    latency_steps: int
    """Age of the agents' measurements in control steps."""

    def fails_at(self, robot: int, step: int) -> bool:
        """Whether ``robot``'s applied input is zero at control ``step``."""
        return robot == self.failed_robot and step >= self.failure_step


def draw_episode(config: PushingConfig, seed: int) -> EpisodeDraw:
    """The hidden parameters of episode ``seed`` under ``config``'s randomization."""
    dr = config.randomization
    n = config.robots.count
    failure = config.failure

    failed = failure.robot if failure.enabled else NO_FAILURE
    step = failure_step_of(failure.time_s, config.timing.control_period_s)
    if dr.failure_probabilities:
        choice = int(
            episode_generator(seed, _STREAM_FAILURE).choice(n + 1, p=dr.failure_probabilities)
        )
        failed = NO_FAILURE if choice == n else choice
    if dr.failure_time_range_s:
        low, high = dr.failure_time_range_s
        time_s = episode_generator(seed, _STREAM_FAILURE_TIME).uniform(low, high)
        step = failure_step_of(float(time_s), config.timing.control_period_s)

    goal = tuple(float(v) for v in config.episode.goal_m)
    if any(dr.goal_offset_m):
        offset = episode_generator(seed, _STREAM_GOAL).uniform(-1.0, 1.0, size=2)
        goal = tuple(float(g + o * w) for g, o, w in zip(goal, offset, dr.goal_offset_m))

    physics = episode_generator(seed, _STREAM_PHYSICS)
    mass = float(physics.uniform(*dr.payload_mass_scale))
    friction = float(physics.uniform(*dr.payload_friction_scale))
    drive = tuple(float(v) for v in physics.uniform(*dr.drive_force_scale, size=n))

    positions = np.array(config.robots.initial_positions_m, dtype=np.float64)
    yaws = np.array(config.robots.initial_yaws_rad, dtype=np.float64)
    if dr.robot_position_jitter_m or dr.robot_yaw_jitter_rad:
        start = episode_generator(seed, _STREAM_START)
        positions = positions + dr.robot_position_jitter_m * start.uniform(-1, 1, size=(n, 2))
        yaws = yaws + dr.robot_yaw_jitter_rad * start.uniform(-1, 1, size=n)

    low_latency, high_latency = dr.pose_latency_steps
    latency = low_latency
    if high_latency > low_latency:
        latency = int(
            episode_generator(seed, _STREAM_LATENCY).integers(low_latency, high_latency + 1)
        )

    return EpisodeDraw(
        failed_robot=failed,
        failure_step=step,
        goal_m=goal,
        payload_mass_scale=mass,
        payload_friction_scale=friction,
        drive_force_scale=drive,
        robot_positions_m=tuple((float(x), float(y)) for x, y in positions),
        robot_yaws_rad=tuple(float(v) for v in yaws),
        latency_steps=latency,
    )


def pose_noise(config: PushingConfig, seed: int) -> np.ndarray:
    """``(T + 1, 1 + N, 3)`` measurement noise of episode ``seed`` for each control step's
    observation (step 0 is the reset's): x [m], y [m] and yaw [rad] of the payload, then of
    each robot, with both standard deviations scaled by the episode's draw of
    ``pose_noise_scale``. Zeros when the config adds no noise."""
    dr = config.randomization
    shape = (config.timing.episode_steps + 1, 1 + config.robots.count, 3)
    if not (dr.pose_noise_m or dr.pose_noise_rad):
        return np.zeros(shape)
    noise = episode_generator(seed, _STREAM_NOISE).standard_normal(shape)
    low, high = dr.pose_noise_scale
    # Its own stream, and no draw at a fixed scale: configs without the range keep their noise.
    scale = (
        low
        if high == low
        else float(episode_generator(seed, _STREAM_NOISE_SCALE).uniform(low, high))
    )
    noise[..., :2] *= dr.pose_noise_m * scale
    noise[..., 2] *= dr.pose_noise_rad * scale
    return noise


def answer_losses(config: PushingConfig, seed: int, num_fields: int) -> np.ndarray:
    """``(T + 1, N, N, L)`` bool: which received fields of episode ``seed`` are lost at each
    control step (receiver, sender, field). All False when the config loses nothing."""
    n = config.robots.count
    shape = (config.timing.episode_steps + 1, n, n, num_fields)
    p = config.randomization.answer_loss_probability
    if p == 0:
        return np.zeros(shape, dtype=bool)
    return episode_generator(seed, _STREAM_LOSS).random(shape) < p


def world_randomization_only(config: PushingConfig) -> PushingConfig:
    """``config`` with only the world's randomization: the failure, the physics and the robot
    starts, drawn per episode as before. The goal is the nominal one and the agents measure
    exactly, at once, and lose no answer. This is what the ROS graph's simulator draws from an
    episode's seed (``et_core.tasks.pushing.world``): there the goal is the operator's, and noise, latency and
    lost answers are the graph's own, not the config's. Lockstep graph episodes therefore equal
    offline episodes of this config. A ValueError for another task's config: only pushing has
    this setting."""
    if not isinstance(config, PushingConfig):
        raise ValueError(f"only for pushing policies, not {config.task!r}")  # noqa: TRY004 (a bad task choice, reported as one line)
    r = replace(
        config.randomization,
        goal_offset_m=(0.0, 0.0),
        pose_noise_m=0.0,
        pose_noise_rad=0.0,
        pose_latency_steps=(0, 0),
        answer_loss_probability=0.0,
    )
    return replace(config, randomization=r)


__all__ = [
    "NO_FAILURE",
    "EpisodeDraw",
    "answer_losses",
    "draw_episode",
    "failure_step_of",
    "pose_noise",
    "world_randomization_only",
]
