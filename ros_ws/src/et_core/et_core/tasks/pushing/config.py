"""The pushing task's config schema (``pushing.yaml`` in this folder is the paper's setting,
``pushing-dr.yaml`` its domain-randomized variant).

The shared sections (timing, payload, comm, mocap) and the strict loader are
:mod:`et_core.config`'s. Torch-free: the robot profile's server reads it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from et_core.config import (
    CommConfig,
    MocapConfig,
    PayloadConfig,
    TimingConfig,
    non_negative,
    positive,
    require,
    value_range,
)


@dataclass(frozen=True)
class RobotConfig:
    """Circular unicycle robots for the pushing task (paper V-B, Table II)."""

    count: int
    """Number of robots N."""
    radius_m: float
    """Robot radius [m]."""
    mass_kg: float
    """Robot mass [kg]."""
    inertia_kgm2: float
    """Robot moment of inertia [kg m^2]."""
    max_speed_mps: float
    """Bound on the forward velocity command |u_v| [m/s]."""
    max_turn_rate_radps: float
    """Bound on the angular velocity command |u_omega| [rad/s]."""
    drive_force_n: float
    """Largest force the wheels can exert, along and across the heading [N]: the robot tracks
    its command exactly unless that would need more (it then saturates and may be pushed)."""
    drive_torque_nm: float
    """Largest yaw torque the wheels can exert [N m]."""
    initial_positions_m: tuple[tuple[float, float], ...]
    """Fixed initial robot positions in the world frame [m], one (x, y) per robot."""
    initial_yaws_rad: tuple[float, ...]
    """Fixed initial robot yaws [rad]."""

    def validate(self, key: str) -> None:
        require(
            isinstance(self.count, int) and self.count >= 1,
            f"{key}.count",
            f"must be an integer >= 1, got {self.count!r}",
        )
        for name in (
            "radius_m",
            "mass_kg",
            "inertia_kgm2",
            "max_speed_mps",
            "max_turn_rate_radps",
            "drive_force_n",
            "drive_torque_nm",
        ):
            positive(getattr(self, name), f"{key}.{name}")
        require(
            len(self.initial_positions_m) == self.count,
            f"{key}.initial_positions_m",
            f"needs {self.count} entries (one per robot), got {len(self.initial_positions_m)}",
        )
        for pos in self.initial_positions_m:
            require(
                len(pos) == 2 and all(math.isfinite(v) for v in pos),
                f"{key}.initial_positions_m",
                f"each entry must be a finite [x, y], got {pos!r}",
            )
        require(
            len(self.initial_yaws_rad) == self.count,
            f"{key}.initial_yaws_rad",
            f"needs {self.count} entries (one per robot), got {len(self.initial_yaws_rad)}",
        )


@dataclass(frozen=True)
class ContactConfig:
    """Penalty-spring contacts (paper Table II)."""

    payload_robot_stiffness_npm: float
    """Spring constant between payload and robot [N/m]: force k * penetration along the normal."""
    robot_robot_stiffness_npm: float
    """Spring constant between two robots [N/m]."""

    def validate(self, key: str) -> None:
        positive(self.payload_robot_stiffness_npm, f"{key}.payload_robot_stiffness_npm")
        positive(self.robot_robot_stiffness_npm, f"{key}.robot_robot_stiffness_npm")


@dataclass(frozen=True)
class FailureConfig:
    """Actuator failure: a robot's applied input becomes zero from a given time on."""

    enabled: bool
    """Whether the failure happens at all (the heuristic's solvability test turns it off)."""
    robot: int
    """Index of the failing robot (0 is the paper's robot 1)."""
    time_s: float
    """Failure time [s]: the robot's applied input is zero for every control step starting at or
    after this time. No agent is told."""

    def validate(self, key: str, num_robots: int) -> None:
        require(isinstance(self.enabled, bool), f"{key}.enabled", "must be true or false")
        require(
            isinstance(self.robot, int) and 0 <= self.robot < num_robots,
            f"{key}.robot",
            f"must be a robot index in [0, {num_robots}), got {self.robot!r}",
        )
        non_negative(self.time_s, f"{key}.time_s")


@dataclass(frozen=True)
class PushingEpisodeConfig:
    """Per-episode initial state and goal for pushing."""

    payload_position_m: tuple[float, float]
    """Fixed initial payload position [m]."""
    goal_m: tuple[float, float]
    """Fixed goal x* of the payload [m]."""
    initial_yaw_half_range_rad: float
    """The payload's initial yaw is uniform in [-a, a]."""

    def validate(self, key: str) -> None:
        require(len(self.payload_position_m) == 2, f"{key}.payload_position_m", "must be [x, y]")
        require(len(self.goal_m) == 2, f"{key}.goal_m", "must be [x, y]")
        non_negative(self.initial_yaw_half_range_rad, f"{key}.initial_yaw_half_range_rad")


@dataclass(frozen=True)
class RandomizationConfig:
    """Domain randomization of the pushing task (issue 9), drawn once per episode from the
    episode's seed (:mod:`et_core.tasks.pushing.randomization`), so an episode is the same
    whatever the batch. Every default is "off": the paper's setting. ``pushing-dr.yaml`` (this
    folder) turns them on; the ranges are justified in ``docs/tasks.md``."""

    failure_probabilities: tuple[float, ...] = ()
    """Probability that each robot is the one that fails (robot 0 first), then that none fails:
    N + 1 entries summing to 1. Empty: the ``failure`` section decides (always its robot)."""
    failure_time_range_s: tuple[float, ...] = ()
    """``[earliest, latest]`` failure time [s], uniform. Empty: ``failure.time_s``."""
    goal_offset_m: tuple[float, float] = (0.0, 0.0)
    """Half widths (x, y) of the box around ``episode.goal_m`` the goal is drawn from [m]."""
    payload_mass_scale: tuple[float, float] = (1.0, 1.0)
    """``[low, high]`` factor on the payload's mass and inertia (a denser payload), uniform."""
    payload_friction_scale: tuple[float, float] = (1.0, 1.0)
    """``[low, high]`` factor on both floor friction coefficients of the payload, uniform."""
    drive_force_scale: tuple[float, float] = (1.0, 1.0)
    """``[low, high]`` factor on each robot's wheel force and torque limits, drawn per robot."""
    robot_position_jitter_m: float = 0.0
    """Each robot starts uniformly within +-this of its configured x and y [m]."""
    robot_yaw_jitter_rad: float = 0.0
    """Each robot's initial heading is uniformly within +-this of its configured yaw [rad]."""
    pose_noise_m: float = 0.0
    """Standard deviation of Gaussian noise on every measured position (payload and robots),
    drawn each control step [m]. The velocities the agents see are the finite differences a
    mocap estimator would add: the true velocity plus (noise_t - noise_t-1) / control period."""
    pose_noise_rad: float = 0.0
    """Standard deviation of Gaussian noise on every measured yaw, each control step [rad]."""
    pose_noise_scale: tuple[float, float] = (1.0, 1.0)
    """``[low, high]`` factor on both noise standard deviations above, drawn per episode,
    uniform: rigs and calibrations differ, and a low end of 0 trains on a noise-free mocap too
    (a well-calibrated rig, or the graph's simulated one), which a policy trained only at the
    full noise may not handle."""
    pose_latency_steps: tuple[int, int] = (0, 0)
    """``[min, max]`` age of what the agents measure, in control steps (an integer drawn per
    episode, uniform): poses and velocities are those of that many steps earlier. The inputs a
    robot applied are its own and never late."""
    answer_loss_probability: float = 0.0
    """Probability that one received field is lost (the agent then holds -1 for it), for each
    field, sender, receiver and step independently. A lost field is not charged (C, eq. 10,
    counts what arrives); its request still costs in the reward (eq. 5)."""

    def validate(self, key: str, num_robots: int) -> None:
        probs = self.failure_probabilities
        if probs:
            require(
                len(probs) == num_robots + 1,
                f"{key}.failure_probabilities",
                f"needs {num_robots + 1} entries (one per robot, then 'none'), got {len(probs)}",
            )
            require(
                all(math.isfinite(p) and p >= 0 for p in probs) and abs(sum(probs) - 1) < 1e-6,
                f"{key}.failure_probabilities",
                f"must be probabilities >= 0 summing to 1, got {list(probs)!r}",
            )
        if self.failure_time_range_s:
            value_range(self.failure_time_range_s, f"{key}.failure_time_range_s", lowest=0.0)
        require(
            all(math.isfinite(v) and v >= 0 for v in self.goal_offset_m),
            f"{key}.goal_offset_m",
            f"must be two finite half widths >= 0, got {list(self.goal_offset_m)!r}",
        )
        for name in ("payload_mass_scale", "drive_force_scale"):
            value_range(getattr(self, name), f"{key}.{name}", lowest=1e-3)
        value_range(self.payload_friction_scale, f"{key}.payload_friction_scale", lowest=0.0)
        for name in ("robot_position_jitter_m", "robot_yaw_jitter_rad"):
            non_negative(getattr(self, name), f"{key}.{name}")
        for name in ("pose_noise_m", "pose_noise_rad"):
            non_negative(getattr(self, name), f"{key}.{name}")
        value_range(self.pose_noise_scale, f"{key}.pose_noise_scale", lowest=0.0)
        value_range(self.pose_latency_steps, f"{key}.pose_latency_steps", lowest=0)
        require(
            self.pose_latency_steps[1] <= 8,
            f"{key}.pose_latency_steps",
            f"at most 8 steps (2 s at 4 Hz), got {list(self.pose_latency_steps)!r}",
        )
        p = self.answer_loss_probability
        require(
            isinstance(p, float) and 0.0 <= p < 1.0,
            f"{key}.answer_loss_probability",
            f"must be in [0, 1), got {p!r}",
        )

    @property
    def measurement_randomized(self) -> bool:
        """Whether the agents' measurements differ from the true state (noise, latency)."""
        noisy = (self.pose_noise_m or self.pose_noise_rad) and self.pose_noise_scale[1] > 0
        return bool(noisy or self.pose_latency_steps[1])


@dataclass(frozen=True)
class PushingConfig:
    """Cooperative pushing with actuator failure (paper V-B, Table II)."""

    task: str
    """Task name, always ``pushing``."""
    timing: TimingConfig
    payload: PayloadConfig
    robots: RobotConfig
    contacts: ContactConfig
    failure: FailureConfig
    episode: PushingEpisodeConfig
    comm: CommConfig
    success_radius_m: float
    """Success: final payload position within this distance of the goal [m]."""
    gravity_mps2: float = 9.81
    """Gravitational acceleration [m/s^2]."""
    mocap: MocapConfig = MocapConfig()  # noqa: RUF009 - frozen (et_core.config), so shared safely
    """Mocap pose plausibility in the graph."""
    randomization: RandomizationConfig = RandomizationConfig()
    """Domain randomization (all off by default: the paper's setting)."""

    @property
    def num_agents(self) -> int:
        return self.robots.count

    def validate(self) -> None:
        require(self.task == "pushing", "task", f"must be 'pushing', got {self.task!r}")
        self.mocap.validate("mocap")
        self.timing.validate("timing")
        self.payload.validate("payload")
        self.robots.validate("robots")
        self.contacts.validate("contacts")
        self.failure.validate("failure", self.robots.count)
        self.randomization.validate("randomization", self.robots.count)
        self.episode.validate("episode")
        self.comm.validate("comm")
        positive(self.success_radius_m, "success_radius_m")
        positive(self.gravity_mps2, "gravity_mps2")


__all__ = [
    "ContactConfig",
    "FailureConfig",
    "PushingConfig",
    "PushingEpisodeConfig",
    "RandomizationConfig",
    "RobotConfig",
]
