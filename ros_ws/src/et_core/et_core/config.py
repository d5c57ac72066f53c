"""Task configuration: YAML values loaded into frozen, validated dataclasses.

One YAML file per task (``et_core/configs/<task>.yaml``) is the single source read by the
batched simulator, the trainer, the ROS nodes and the tests. Unknown keys, missing keys and
invalid values raise :class:`ConfigError` naming the offending key (``payload.mass_kg``).
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import yaml

from et_core.modes import COMM_MODES  # re-exported: the mode names, from the registry

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
TASK_NAMES = ("transport", "pushing")
SHIPPED_CONFIGS = ("transport", "pushing", "pushing-dr")
"""Config names ``load_task_config`` finds in ``CONFIG_DIR``: a task's paper setting under the
task's name, and variants (``pushing-dr``: domain randomization) whose YAML names the task."""


class ConfigError(ValueError):
    """A task configuration is malformed; the message names the key."""


def _require(condition: bool, key: str, message: str) -> None:
    if not condition:
        raise ConfigError(f"{key}: {message}")


def _positive(value: float, key: str) -> None:
    _require(
        isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
        key,
        f"must be a finite number > 0, got {value!r}",
    )


def _non_negative(value: float, key: str) -> None:
    _require(
        isinstance(value, (int, float)) and math.isfinite(value) and value >= 0,
        key,
        f"must be a finite number >= 0, got {value!r}",
    )


@dataclass(frozen=True)
class PayloadConfig:
    """Square payload sliding on the floor."""

    side_m: float
    """Edge length of the square payload [m]."""
    mass_kg: float
    """Payload mass [kg]."""
    inertia_kgm2: float
    """Moment of inertia about the vertical axis through the centre [kg m^2]."""
    friction_coefficient: float
    """Translational Coulomb friction coefficient mu against the floor: the friction force is
    mu * m * g against the motion, applied so that it never reverses a velocity within a step."""
    rotational_friction_nms: float
    """Rotational (viscous) friction coefficient c [N m s]: torque -c * omega. Integrated exactly
    (exponential decay) because c * dt / I is far beyond explicit Euler's stability limit."""

    def validate(self, key: str) -> None:
        for name in ("side_m", "mass_kg", "inertia_kgm2"):
            _positive(getattr(self, name), f"{key}.{name}")
        _non_negative(self.friction_coefficient, f"{key}.friction_coefficient")
        _non_negative(self.rotational_friction_nms, f"{key}.rotational_friction_nms")


@dataclass(frozen=True)
class CommConfig:
    """Event-triggered communication and its cost in the reward (eq. 5)."""

    penalty_lambda: float
    """lambda in eq. (5): weight of ||w_i||_1 + ||z_i||_1 in the reward."""
    low_rate_period_s: float
    """Period of the low-fixed-rate baseline schedule [s]: all fields from every agent are
    received at the control steps whose start time is a multiple of this period (t = 0 included)."""

    def validate(self, key: str) -> None:
        _non_negative(self.penalty_lambda, f"{key}.penalty_lambda")
        _positive(self.low_rate_period_s, f"{key}.low_rate_period_s")


@dataclass(frozen=True)
class TimingConfig:
    """Control and integration timing."""

    control_period_s: float
    """Control period [s]: one policy step (one env-step)."""
    dynamics_dt_s: float
    """Integration step of the dynamics [s]; control_period_s must be a whole multiple of it."""
    episode_steps: int
    """Control steps per episode (T)."""

    @property
    def substeps(self) -> int:
        return round(self.control_period_s / self.dynamics_dt_s)

    def validate(self, key: str) -> None:
        _positive(self.control_period_s, f"{key}.control_period_s")
        _positive(self.dynamics_dt_s, f"{key}.dynamics_dt_s")
        ratio = self.control_period_s / self.dynamics_dt_s
        _require(
            abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1,
            f"{key}.dynamics_dt_s",
            f"control_period_s ({self.control_period_s}) must be a whole multiple of it",
        )
        _require(
            isinstance(self.episode_steps, int) and self.episode_steps > 0,
            f"{key}.episode_steps",
            f"must be an integer > 0, got {self.episode_steps!r}",
        )


@dataclass(frozen=True)
class TransportAgentsConfig:
    """Point agents rigidly attached to the payload's edges (paper V-A)."""

    count: int
    """Number of agents N, placed evenly around the edge starting at the +x edge midpoint
    (N = 4 puts one at each edge midpoint)."""
    force_bound_n: float
    """Bound on each world-frame force component: |f_x|, |f_y| <= force_bound_n [N]."""

    def validate(self, key: str) -> None:
        _require(
            isinstance(self.count, int) and self.count >= 1,
            f"{key}.count",
            f"must be an integer >= 1, got {self.count!r}",
        )
        _positive(self.force_bound_n, f"{key}.force_bound_n")


@dataclass(frozen=True)
class TransportGoalConfig:
    """Per-episode initial state and goal distribution for transport."""

    goal_half_width_m: float
    """The goal x* is uniform in the square [-w, w]^2 around the payload's start (the origin)."""
    initial_yaw_half_range_rad: float
    """The payload's initial yaw is uniform in [-a, a]."""

    def validate(self, key: str) -> None:
        _positive(self.goal_half_width_m, f"{key}.goal_half_width_m")
        _non_negative(self.initial_yaw_half_range_rad, f"{key}.initial_yaw_half_range_rad")


@dataclass(frozen=True)
class TransportConfig:
    """Cooperative transport with agents rigidly attached to the payload (paper V-A, Table I)."""

    task: str
    """Task name, always ``transport``."""
    timing: TimingConfig
    payload: PayloadConfig
    agents: TransportAgentsConfig
    episode: TransportGoalConfig
    comm: CommConfig
    success_radius_m: float
    """An episode succeeds when the final payload position is within this distance of x* [m]."""
    gravity_mps2: float = 9.81
    """Gravitational acceleration [m/s^2] (for mu * m * g)."""

    @property
    def num_agents(self) -> int:
        return self.agents.count

    def validate(self) -> None:
        _require(self.task == "transport", "task", f"must be 'transport', got {self.task!r}")
        self.timing.validate("timing")
        self.payload.validate("payload")
        self.agents.validate("agents")
        self.episode.validate("episode")
        self.comm.validate("comm")
        _positive(self.success_radius_m, "success_radius_m")
        _positive(self.gravity_mps2, "gravity_mps2")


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
        _require(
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
            _positive(getattr(self, name), f"{key}.{name}")
        _require(
            len(self.initial_positions_m) == self.count,
            f"{key}.initial_positions_m",
            f"needs {self.count} entries (one per robot), got {len(self.initial_positions_m)}",
        )
        for pos in self.initial_positions_m:
            _require(
                len(pos) == 2 and all(math.isfinite(v) for v in pos),
                f"{key}.initial_positions_m",
                f"each entry must be a finite [x, y], got {pos!r}",
            )
        _require(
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
        _positive(self.payload_robot_stiffness_npm, f"{key}.payload_robot_stiffness_npm")
        _positive(self.robot_robot_stiffness_npm, f"{key}.robot_robot_stiffness_npm")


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
        _require(isinstance(self.enabled, bool), f"{key}.enabled", "must be true or false")
        _require(
            isinstance(self.robot, int) and 0 <= self.robot < num_robots,
            f"{key}.robot",
            f"must be a robot index in [0, {num_robots}), got {self.robot!r}",
        )
        _non_negative(self.time_s, f"{key}.time_s")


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
        _require(len(self.payload_position_m) == 2, f"{key}.payload_position_m", "must be [x, y]")
        _require(len(self.goal_m) == 2, f"{key}.goal_m", "must be [x, y]")
        _non_negative(self.initial_yaw_half_range_rad, f"{key}.initial_yaw_half_range_rad")


@dataclass(frozen=True)
class MocapConfig:
    """Plausibility of motion-capture poses (the graph's servers; training never sees them).
    Every value is ours (the paper's demo does not say how it filtered its mocap); a task YAML
    may set them in a ``mocap:`` section, and a policy recorded without one gets these."""

    max_body_speed_mps: float = 2.0
    """A pose farther from the body's last one than this speed allows (plus the slack) is a
    jump, rejected [m/s]; 10x the robots' top speed, so real motion never trips it."""
    jump_slack_m: float = 0.05
    """Distance allowed on top of the speed bound, for measurement noise between samples [m]."""
    max_stamp_ahead_s: float = 0.5
    """A pose stamped more than this ahead of the receiver's clock is rejected [s]."""
    quaternion_tolerance: float = 0.05
    """A quaternion whose norm differs from 1 by more than this is rejected."""
    reseed_after: int = 3
    """This many consecutive rejected (out of order or jump) samples that agree with each
    other restart the track from them: one bad accepted sample cannot freeze a track."""

    def validate(self, key: str) -> None:
        _positive(self.max_body_speed_mps, f"{key}.max_body_speed_mps")
        _non_negative(self.jump_slack_m, f"{key}.jump_slack_m")
        _positive(self.max_stamp_ahead_s, f"{key}.max_stamp_ahead_s")
        _positive(self.quaternion_tolerance, f"{key}.quaternion_tolerance")
        _require(self.reseed_after >= 2, f"{key}.reseed_after", "must be >= 2 samples")


def _range(value: tuple[float, ...], key: str, *, lowest: float | None = None) -> None:
    """``value`` is ``[low, high]`` with finite ``low <= high`` (and ``low >= lowest``)."""
    _require(len(value) == 2, key, f"must be [low, high], got {list(value)!r}")
    low, high = value
    _require(
        math.isfinite(low) and math.isfinite(high), key, f"must be finite, got {list(value)!r}"
    )
    _require(low <= high, key, f"low must not exceed high, got {list(value)!r}")
    if lowest is not None:
        _require(low >= lowest, key, f"low must be >= {lowest}, got {list(value)!r}")


@dataclass(frozen=True)
class RandomizationConfig:
    """Domain randomization of the pushing task (issue 9), drawn once per episode from the
    episode's seed (:mod:`et_core.randomization`), so an episode is the same whatever the batch.
    Every default is "off": the paper's setting. ``configs/pushing-dr.yaml`` turns them on; the
    ranges are justified in ``docs/tasks.md``."""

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
    pose_latency_steps: tuple[int, int] = (0, 0)
    """``[min, max]`` age of what the agents measure, in control steps (an integer drawn per
    episode, uniform): poses and velocities are those of that many steps earlier. The inputs a
    robot applied are its own and never late."""
    answer_loss_probability: float = 0.0
    """Probability that one received field is lost (the agent then holds -1 for it), for each
    field, sender, receiver and step independently; the request is still charged."""

    def validate(self, key: str, num_robots: int) -> None:
        probs = self.failure_probabilities
        if probs:
            _require(
                len(probs) == num_robots + 1,
                f"{key}.failure_probabilities",
                f"needs {num_robots + 1} entries (one per robot, then 'none'), got {len(probs)}",
            )
            _require(
                all(math.isfinite(p) and p >= 0 for p in probs) and abs(sum(probs) - 1) < 1e-6,
                f"{key}.failure_probabilities",
                f"must be probabilities >= 0 summing to 1, got {list(probs)!r}",
            )
        if self.failure_time_range_s:
            _range(self.failure_time_range_s, f"{key}.failure_time_range_s", lowest=0.0)
        _require(
            all(math.isfinite(v) and v >= 0 for v in self.goal_offset_m),
            f"{key}.goal_offset_m",
            f"must be two finite half widths >= 0, got {list(self.goal_offset_m)!r}",
        )
        for name in ("payload_mass_scale", "drive_force_scale"):
            _range(getattr(self, name), f"{key}.{name}", lowest=1e-3)
        _range(self.payload_friction_scale, f"{key}.payload_friction_scale", lowest=0.0)
        for name in ("robot_position_jitter_m", "robot_yaw_jitter_rad"):
            _non_negative(getattr(self, name), f"{key}.{name}")
        for name in ("pose_noise_m", "pose_noise_rad"):
            _non_negative(getattr(self, name), f"{key}.{name}")
        _range(self.pose_latency_steps, f"{key}.pose_latency_steps", lowest=0)
        _require(
            self.pose_latency_steps[1] <= 8,
            f"{key}.pose_latency_steps",
            f"at most 8 steps (2 s at 4 Hz), got {list(self.pose_latency_steps)!r}",
        )
        p = self.answer_loss_probability
        _require(
            isinstance(p, float) and 0.0 <= p < 1.0,
            f"{key}.answer_loss_probability",
            f"must be in [0, 1), got {p!r}",
        )

    @property
    def measurement_randomized(self) -> bool:
        """Whether the agents' measurements differ from the true state (noise, latency)."""
        return bool(self.pose_noise_m or self.pose_noise_rad or self.pose_latency_steps[1])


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
    mocap: MocapConfig = MocapConfig()
    """Mocap pose plausibility in the graph."""
    randomization: RandomizationConfig = RandomizationConfig()
    """Domain randomization (all off by default: the paper's setting)."""

    @property
    def num_agents(self) -> int:
        return self.robots.count

    def validate(self) -> None:
        _require(self.task == "pushing", "task", f"must be 'pushing', got {self.task!r}")
        self.mocap.validate("mocap")
        self.timing.validate("timing")
        self.payload.validate("payload")
        self.robots.validate("robots")
        self.contacts.validate("contacts")
        self.failure.validate("failure", self.robots.count)
        self.randomization.validate("randomization", self.robots.count)
        self.episode.validate("episode")
        self.comm.validate("comm")
        _positive(self.success_radius_m, "success_radius_m")
        _positive(self.gravity_mps2, "gravity_mps2")


TaskConfig = TransportConfig | PushingConfig
_SCHEMAS: dict[str, type] = {"transport": TransportConfig, "pushing": PushingConfig}

T = TypeVar("T")


def _convert(tp: Any, value: Any, key: str) -> Any:
    """Convert a YAML value to the annotated type ``tp``, naming ``key`` on error."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, key)
    if origin is tuple:
        _require(isinstance(value, (list, tuple)), key, f"must be a list, got {value!r}")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
        _require(len(value) == len(args), key, f"must have {len(args)} entries, got {len(value)}")
        return tuple(_convert(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if tp is float:
        _require(
            isinstance(value, (int, float)) and not isinstance(value, bool),
            key,
            f"must be a number, got {value!r}",
        )
        return float(value)
    if tp is int:
        _require(
            isinstance(value, int) and not isinstance(value, bool),
            key,
            f"must be an integer, got {value!r}",
        )
        return value
    if tp is bool:
        _require(isinstance(value, bool), key, f"must be true or false, got {value!r}")
        return value
    if tp is str:
        _require(isinstance(value, str), key, f"must be a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config type {tp!r} at {key}")


def _build(cls: type[T], data: Any, prefix: str = "") -> T:
    """Build dataclass ``cls`` from a mapping, rejecting unknown and missing keys."""
    where = prefix or "<root>"
    _require(isinstance(data, Mapping), where, f"must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        key = f"{prefix}.{unknown[0]}" if prefix else str(unknown[0])
        raise ConfigError(f"{key}: unknown key (allowed here: {', '.join(sorted(fields))})")
    kwargs = {}
    for name, f in fields.items():
        key = f"{prefix}.{name}" if prefix else name
        if name not in data:
            has_default = f.default is not dataclasses.MISSING
            _require(has_default, key, "missing required key")
            continue
        kwargs[name] = _convert(hints[name], data[name], key)
    return cls(**kwargs)


def build_dataclass(cls: type[T], data: Any) -> T:
    """Build any config dataclass from a mapping with the same strict rules (unknown and
    missing keys, wrong types are errors that name the key); e.g. the robot rig file."""
    return _build(cls, data)


def config_from_dict(data: Mapping[str, Any]) -> TaskConfig:
    """Build and validate a task config from a plain mapping (e.g. parsed YAML)."""
    _require(isinstance(data, Mapping), "<root>", "config must be a mapping")
    task = data.get("task")
    _require(task in _SCHEMAS, "task", f"must be one of {', '.join(TASK_NAMES)}, got {task!r}")
    config = _build(_SCHEMAS[task], data)
    config.validate()
    return config


def load_task_config(
    name_or_path: str | Path, overrides: Mapping[str, Any] | None = None
) -> TaskConfig:
    """Load a task config by task name (``pushing``) or YAML path.

    ``overrides`` maps dotted keys to values (``{"timing.episode_steps": 10}``) and is applied
    before validation, so a test can shrink the real config without copying it.
    """
    path = Path(name_or_path)
    if str(name_or_path) in SHIPPED_CONFIGS:
        path = CONFIG_DIR / f"{name_or_path}.yaml"
    if not path.is_file():
        raise ConfigError(
            f"unknown task {str(name_or_path)!r}: neither a shipped config "
            f"({', '.join(SHIPPED_CONFIGS)}) nor a YAML file"
        )
    data = _read_yaml(path)
    if overrides:
        try:  # complete the sections the YAML leaves to their defaults, so overrides reach them
            data = config_to_dict(config_from_dict(data))
        except ConfigError:
            pass  # the YAML itself is wrong: reported below, after the overrides
        data = apply_overrides(data, overrides)
    try:
        return config_from_dict(data)
    except ConfigError as error:
        raise ConfigError(f"{path.name}: {error}") from None


def _read_yaml(path: Path, seen: tuple[Path, ...] = ()) -> Any:
    """The YAML at ``path``; a mapping with ``extends: <shipped config>`` is that config with
    this file's sections merged over it key by key (a variant names only what it changes)."""
    with path.open() as stream:
        try:
            data = yaml.safe_load(stream)
        except yaml.YAMLError as error:
            raise ConfigError(f"{path}: not valid YAML: {error}") from error
    if not isinstance(data, Mapping) or "extends" not in data:
        return data
    base_name = data["extends"]
    _require(
        base_name in SHIPPED_CONFIGS,
        f"{path.name}: extends",
        f"must name a shipped config ({', '.join(SHIPPED_CONFIGS)}), got {base_name!r}",
    )
    base_path = CONFIG_DIR / f"{base_name}.yaml"
    _require(base_path not in seen, f"{path.name}: extends", f"cycle through {base_name!r}")
    merged = _read_yaml(base_path, (*seen, path))

    def merge(into: dict, update: Mapping) -> dict:
        for key, value in update.items():
            if isinstance(value, Mapping) and isinstance(into.get(key), dict):
                merge(into[key], value)
            else:
                into[key] = value
        return into

    return merge(dict(merged), {k: v for k, v in data.items() if k != "extends"})


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Return a deep copy of ``data`` with dotted-key ``overrides`` applied."""
    import copy

    result = copy.deepcopy(dict(data))
    for dotted, value in overrides.items():
        node = result
        parts = dotted.split(".")
        for part in parts[:-1]:
            _require(isinstance(node.get(part), dict), dotted, f"'{part}' is not a section")
            node = node[part]
        _require(parts[-1] in node, dotted, "unknown key")
        node[parts[-1]] = value
    return result


def config_to_dict(config: TaskConfig) -> dict[str, Any]:
    """Plain-dict form of a config (tuples as lists), e.g. for policy metadata."""

    def plain(value: Any) -> Any:
        if isinstance(value, tuple):
            return [plain(v) for v in value]
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        return value

    return plain(dataclasses.asdict(config))


__all__ = [
    "COMM_MODES",
    "CONFIG_DIR",
    "SHIPPED_CONFIGS",
    "TASK_NAMES",
    "CommConfig",
    "ConfigError",
    "PushingConfig",
    "RandomizationConfig",
    "TaskConfig",
    "TransportConfig",
    "apply_overrides",
    "build_dataclass",
    "config_from_dict",
    "config_to_dict",
    "load_task_config",
]
