"""The task registry: one entry per task, found by name (after BenchMARL's environment registry
and VMAS's scenario + heuristic side by side), and the two look-ups built on it: ``make_env``
and ``heuristic_for``.

A task is one folder ``et_core/tasks/<task>/`` and one entry of :data:`TASKS`. The folder holds:

- ``config.py``: its config schema, a frozen dataclass built from the shared sections of
  :mod:`et_core.config` (timing, payload, comm, ...) and its own;
- ``<task>.yaml`` (and variants, e.g. ``pushing-dr.yaml``): its shipped configs, found by name
  by :func:`et_core.config.load_task_config` (``SHIPPED_CONFIGS`` globs ``tasks/*/*.yaml``);
- ``env.py``: its batched environment, a :class:`et_core.tasks.base.TaskEnv`;
- ``heuristic.py``: its scripted controller, ``env -> (B, N, A)`` actions;
- for the ROS graph (:mod:`et_core.tasks.graph` says what each must do): ``world.py``, its
  physics for the simulator node, one episode at a time; ``estimate.py``, its snapshot builder
  (b and the fields from the mocap estimates, numpy only) for the server and the peers; and
  in the entry, the command its agents send (``CommandSpec``) and the setting the graph
  simulates (``graph_setting``);
- whatever else only it uses (pushing: ``physics.py``, ``fields.py``, ``estimate.py``,
  ``randomization.py``).

The entry names the schema and, as ``"module:attribute"``, the env and the heuristic: those are
imported on first use, so this package (and a task's config) imports without torch, as the
robot profile's server and agents need. ``make_env``, ``heuristic_for``, the config loader and
the trainer's defaults look a task up here instead of testing types.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from et_core.config import TaskConfig, load_task_config
from et_core.tasks.graph import CommandSpec, SnapshotBuilder, TaskWorld
from et_core.tasks.pushing.config import PushingConfig
from et_core.tasks.transport.config import TransportConfig

if TYPE_CHECKING:  # torch only where an env is built: not at import time
    import torch

    from et_core.tasks.base import TaskEnv


TWIST_COMMAND = CommandSpec("twist", "cmd_vel", "applied_cmd_vel")
"""Differential-drive robots' velocity commands (pushing)."""


def _load(reference: str) -> Any:
    """The object a ``"package.module:attribute"`` reference names (importing the module)."""
    module, _, attribute = reference.partition(":")
    return getattr(importlib.import_module(module), attribute)


@dataclass(frozen=True)
class Task:
    """Everything the core needs to know about one task."""

    name: str
    """The ``task`` key of its configs; also the name of its folder."""
    config_class: type
    """The config schema (a frozen dataclass of ``et_core/tasks/<task>/config.py``)."""
    env_path: str
    """``"module:class"`` of the batched environment (a :class:`TaskEnv`)."""
    heuristic_path: str
    """``"module:function"`` of the scripted controller: ``env -> (B, N, A)`` actions
    (privileged state, no requests)."""
    trainer_defaults: dict[str, Any] = field(default_factory=dict)
    """``MADDPGConfig`` values of the paper's table for this task (batch and buffer sizes)."""
    env_options: tuple[str, ...] = ()
    """Keyword options of ``make_env`` that this env accepts (e.g. ``compile``)."""
    world_path: str = ""
    """``"module:class"`` of its world for the graph's simulator node (a :class:`TaskWorld`:
    pymunk or torch allowed, the simulator node has both)."""
    snapshot_path: str = ""
    """``"module:class"`` of its :class:`SnapshotBuilder` (numpy only: the robot profile)."""
    command: CommandSpec = TWIST_COMMAND
    """The message its agents' control inputs travel in."""
    graph_setting_path: str = ""
    """``"module:function"`` ``config -> config``: the setting the graph simulates, offline
    (pushing-dr: the world's draws only, ``world_randomization_only``); empty: the config."""

    @property
    def env_class(self) -> type[TaskEnv]:
        """The batched environment class (imports it, and torch, on first use)."""
        return _load(self.env_path)

    @property
    def heuristic(self) -> Callable[[TaskEnv], torch.Tensor]:
        """The scripted controller (imports it, and torch, on first use)."""
        return _load(self.heuristic_path)


TASKS: dict[str, Task] = {
    "transport": Task(
        "transport",
        TransportConfig,
        env_path="et_core.tasks.transport.env:TransportEnv",
        heuristic_path="et_core.tasks.transport.heuristic:transport_heuristic",
        trainer_defaults={"batch_size": 256, "buffer_size": 1_000_000},  # Table I
        world_path="et_core.tasks.transport.world:TransportWorld",
        snapshot_path="et_core.tasks.transport.estimate:TransportSnapshotBuilder",
        command=CommandSpec("wrench", "cmd_wrench", "applied_wrench"),
    ),
    "pushing": Task(
        "pushing",
        PushingConfig,
        env_path="et_core.tasks.pushing.env:PushingEnv",
        heuristic_path="et_core.tasks.pushing.heuristic:pushing_heuristic",
        trainer_defaults={"batch_size": 4096, "buffer_size": 2_000_000},  # Table II
        env_options=("compile",),
        world_path="et_core.tasks.pushing.world:PushingWorld",
        snapshot_path="et_core.tasks.pushing.estimate:PushingSnapshotBuilder",
        graph_setting_path="et_core.tasks.pushing.randomization:world_randomization_only",
    ),
}


def task_named(name: str) -> Task:
    """The registry entry of task ``name``; a ValueError naming the known tasks otherwise."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known: {', '.join(TASKS)}")
    return TASKS[name]


def make_env(
    config: TaskConfig | str,
    batch_size: int,
    comm_mode: str = "event",
    device: torch.device | str = "cpu",
    dtype: torch.dtype | None = None,
    compile: bool = False,
) -> TaskEnv:
    """Build the batched environment of a task config (or shipped config name / YAML path).

    ``dtype`` defaults to ``torch.float32``. ``compile=True`` compiles the pushing dynamics with
    ``torch.compile`` (faster at large B, about a minute to compile); transport has one
    integration step and runs eagerly.
    """
    import torch

    if isinstance(config, str):
        config = load_task_config(config)
    task = task_named(getattr(config, "task", None))
    if not isinstance(config, task.config_class):
        raise TypeError(f"not a {task.name} config: {type(config).__name__}")
    options = {"compile": compile} if "compile" in task.env_options else {}
    return task.env_class(
        config,
        batch_size,
        comm_mode=comm_mode,
        device=device,
        dtype=torch.float32 if dtype is None else dtype,
        **options,
    )


def _task_of(config: TaskConfig | str) -> tuple[TaskConfig, Task]:
    if isinstance(config, str):
        config = load_task_config(config)
    return config, task_named(getattr(config, "task", None))


def make_world(config: TaskConfig | str, **options: Any) -> TaskWorld:
    """The graph simulator's world of a task config (imports pymunk/torch as the task needs);
    ``options``: the world's own (pushing: ``contact_model``)."""
    config, task = _task_of(config)
    return _load(task.world_path)(config, **options)


def make_snapshot_builder(config: TaskConfig | str) -> SnapshotBuilder:
    """The snapshot builder of a task config (numpy only)."""
    config, task = _task_of(config)
    return _load(task.snapshot_path)(config)


def command_spec(config: TaskConfig | str) -> CommandSpec:
    """How the agents of a task config command their robots."""
    return _task_of(config)[1].command


def graph_setting(config: TaskConfig | str) -> TaskConfig:
    """The config offline that the graph simulates (``python -m et_core.evaluate
    --graph-setting``): the task's ``graph_setting`` of it, or the config itself."""
    config, task = _task_of(config)
    return _load(task.graph_setting_path)(config) if task.graph_setting_path else config


def heuristic_for(env: TaskEnv) -> Callable[[torch.Tensor, TaskEnv], torch.Tensor]:
    """The scripted controller of an env's task, as an ``(obs, env) -> actions`` policy."""
    heuristic = task_named(env.config.task).heuristic
    return lambda obs, e: heuristic(e)


__all__ = [
    "TASKS",
    "Task",
    "command_spec",
    "graph_setting",
    "heuristic_for",
    "make_env",
    "make_snapshot_builder",
    "make_world",
    "task_named",
]
