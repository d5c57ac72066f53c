"""Task configuration: YAML values loaded into frozen, validated dataclasses.

This module is the generic part: the strict loader (:func:`load_task_config`, ``extends:``,
dotted-key overrides), the validation helpers, and the sections every task shares (timing,
payload, communication) or any task may carry (mocap plausibility, for the graph). A task's
own schema and its YAML files live in its folder (``et_core/tasks/<task>/config.py`` and
``et_core/tasks/<task>/*.yaml``); the registry (:mod:`et_core.tasks`) names the schema of each
``task:`` key. One YAML file per setting is the single source read by the batched simulator, the
trainer, the ROS nodes and the tests. Unknown keys, missing keys and invalid values raise
:class:`ConfigError` naming the offending key (``payload.mass_kg``).

Nothing here imports a task module at import time (the task configs import this one); the
registry is looked up when a config is built.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, TypeVar

import yaml

from et_core.modes import COMM_MODES  # re-exported: the mode names, from the registry

TASKS_DIR = Path(__file__).resolve().parent / "tasks"
"""The task folders; each holds its shipped YAML configs (``tasks/<task>/<name>.yaml``)."""


def _shipped_configs() -> dict[str, Path]:
    """Every ``tasks/*/*.yaml`` by name (a name twice is an error: the name would be ambiguous)."""
    found: dict[str, Path] = {}
    for path in sorted(TASKS_DIR.glob("*/*.yaml")):
        if path.stem in found:
            raise RuntimeError(
                f"two shipped configs named {path.stem!r}: {found[path.stem]}, {path}"
            )
        found[path.stem] = path
    return found


SHIPPED_CONFIGS: dict[str, Path] = _shipped_configs()
"""Config name -> YAML file, for every ``tasks/*/*.yaml``: what ``load_task_config`` finds by
name. A task's paper setting is under the task's name, and variants (``pushing-dr``: domain
randomization) are YAML files whose ``task:`` (or ``extends:``) names the task."""


class ConfigError(ValueError):
    """A task configuration is malformed; the message names the key."""


def require(condition: bool, key: str, message: str) -> None:
    """Raise :class:`ConfigError` ``"key: message"`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(f"{key}: {message}")


def positive(value: float, key: str) -> None:
    """``value`` (at ``key``) is a finite number > 0."""
    require(
        isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
        key,
        f"must be a finite number > 0, got {value!r}",
    )


def non_negative(value: float, key: str) -> None:
    """``value`` (at ``key``) is a finite number >= 0."""
    require(
        isinstance(value, (int, float)) and math.isfinite(value) and value >= 0,
        key,
        f"must be a finite number >= 0, got {value!r}",
    )


def value_range(value: tuple[float, ...], key: str, *, lowest: float | None = None) -> None:
    """``value`` is ``[low, high]`` with finite ``low <= high`` (and ``low >= lowest``)."""
    require(len(value) == 2, key, f"must be [low, high], got {list(value)!r}")
    low, high = value
    require(math.isfinite(low) and math.isfinite(high), key, f"must be finite, got {list(value)!r}")
    require(low <= high, key, f"low must not exceed high, got {list(value)!r}")
    if lowest is not None:
        require(low >= lowest, key, f"low must be >= {lowest}, got {list(value)!r}")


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
            positive(getattr(self, name), f"{key}.{name}")
        non_negative(self.friction_coefficient, f"{key}.friction_coefficient")
        non_negative(self.rotational_friction_nms, f"{key}.rotational_friction_nms")


@dataclass(frozen=True)
class CommConfig:
    """Event-triggered communication and its cost in the reward (eq. 5)."""

    penalty_lambda: float
    """lambda in eq. (5): weight of ||w_i||_1 + ||z_i||_1 in the reward."""
    low_rate_period_s: float
    """Period of the low-fixed-rate baseline schedule [s]: all fields from every agent are
    received at the control steps whose start time is a multiple of this period (t = 0 included)."""

    def validate(self, key: str) -> None:
        non_negative(self.penalty_lambda, f"{key}.penalty_lambda")
        positive(self.low_rate_period_s, f"{key}.low_rate_period_s")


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
        positive(self.control_period_s, f"{key}.control_period_s")
        positive(self.dynamics_dt_s, f"{key}.dynamics_dt_s")
        ratio = self.control_period_s / self.dynamics_dt_s
        require(
            abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1,
            f"{key}.dynamics_dt_s",
            f"control_period_s ({self.control_period_s}) must be a whole multiple of it",
        )
        require(
            isinstance(self.episode_steps, int) and self.episode_steps > 0,
            f"{key}.episode_steps",
            f"must be an integer > 0, got {self.episode_steps!r}",
        )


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
        positive(self.max_body_speed_mps, f"{key}.max_body_speed_mps")
        non_negative(self.jump_slack_m, f"{key}.jump_slack_m")
        positive(self.max_stamp_ahead_s, f"{key}.max_stamp_ahead_s")
        positive(self.quaternion_tolerance, f"{key}.quaternion_tolerance")
        require(self.reseed_after >= 2, f"{key}.reseed_after", "must be >= 2 samples")


class TaskConfig(Protocol):
    """What every task's config has (each task's schema is a frozen dataclass in
    ``et_core/tasks/<task>/config.py``; code that needs more names the task's class)."""

    @property
    def task(self) -> str:
        """The task's registry name (``et_core.tasks.TASKS``)."""

    @property
    def timing(self) -> TimingConfig: ...

    @property
    def comm(self) -> CommConfig: ...

    @property
    def success_radius_m(self) -> float:
        """Success: final payload position within this distance of the goal [m]."""

    @property
    def num_agents(self) -> int: ...

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first invalid key."""


T = TypeVar("T")


def _convert(tp: Any, value: Any, key: str) -> Any:
    """Convert a YAML value to the annotated type ``tp``, naming ``key`` on error."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, key)
    if origin is tuple:
        require(isinstance(value, (list, tuple)), key, f"must be a list, got {value!r}")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
        require(len(value) == len(args), key, f"must have {len(args)} entries, got {len(value)}")
        return tuple(_convert(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if tp is float:
        require(
            isinstance(value, (int, float)) and not isinstance(value, bool),
            key,
            f"must be a number, got {value!r}",
        )
        return float(value)
    if tp is int:
        require(
            isinstance(value, int) and not isinstance(value, bool),
            key,
            f"must be an integer, got {value!r}",
        )
        return value
    if tp is bool:
        require(isinstance(value, bool), key, f"must be true or false, got {value!r}")
        return value
    if tp is str:
        require(isinstance(value, str), key, f"must be a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config type {tp!r} at {key}")


def _build(cls: type[T], data: Any, prefix: str = "") -> T:
    """Build dataclass ``cls`` from a mapping, rejecting unknown and missing keys."""
    where = prefix or "<root>"
    require(isinstance(data, Mapping), where, f"must be a mapping, got {type(data).__name__}")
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
            require(has_default, key, "missing required key")
            continue
        kwargs[name] = _convert(hints[name], data[name], key)
    return cls(**kwargs)


def build_dataclass(cls: type[T], data: Any) -> T:
    """Build any config dataclass from a mapping with the same strict rules (unknown and
    missing keys, wrong types are errors that name the key); e.g. the robot rig file."""
    return _build(cls, data)


def config_from_dict(data: Mapping[str, Any]) -> TaskConfig:
    """Build and validate a task config from a plain mapping (e.g. parsed YAML)."""
    from et_core.tasks import TASKS  # the registry imports the task schemas, which import this

    require(isinstance(data, Mapping), "<root>", "config must be a mapping")
    task = data.get("task")
    require(task in TASKS, "task", f"must be one of {', '.join(TASKS)}, got {task!r}")
    config = _build(TASKS[task].config_class, data)
    config.validate()
    return config


def load_task_config(
    name_or_path: str | Path, overrides: Mapping[str, Any] | None = None
) -> TaskConfig:
    """Load a task config by shipped config name (``pushing``, ``pushing-dr``: any
    ``tasks/*/<name>.yaml``, see :data:`SHIPPED_CONFIGS`) or YAML path.

    ``overrides`` maps dotted keys to values (``{"timing.episode_steps": 10}``) and is applied
    before validation, so a test can shrink the real config without copying it.
    """
    path = Path(name_or_path)
    if str(name_or_path) in SHIPPED_CONFIGS:
        path = SHIPPED_CONFIGS[str(name_or_path)]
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
    require(
        base_name in SHIPPED_CONFIGS,
        f"{path.name}: extends",
        f"must name a shipped config ({', '.join(SHIPPED_CONFIGS)}), got {base_name!r}",
    )
    base_path = SHIPPED_CONFIGS[base_name]
    require(base_path not in seen, f"{path.name}: extends", f"cycle through {base_name!r}")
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
            require(isinstance(node.get(part), dict), dotted, f"'{part}' is not a section")
            node = node[part]
        require(parts[-1] in node, dotted, "unknown key")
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
    "SHIPPED_CONFIGS",
    "TASKS_DIR",
    "CommConfig",
    "ConfigError",
    "MocapConfig",
    "PayloadConfig",
    "TaskConfig",
    "TimingConfig",
    "apply_overrides",
    "build_dataclass",
    "config_from_dict",
    "config_to_dict",
    "load_task_config",
    "non_negative",
    "positive",
    "require",
    "value_range",
]
