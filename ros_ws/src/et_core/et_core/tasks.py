"""The task registry: one entry per task, found by name (after BenchMARL's environment registry
and VMAS's scenario + heuristic side by side).

Adding a task is its config schema (``et_core.config``), its YAML (``configs/``), its env
(``envs/``), its heuristic and one line here; ``make_env``, ``heuristic_for`` and the trainer's
defaults look it up instead of testing types.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import torch

from et_core.config import PushingConfig, TransportConfig
from et_core.envs.base import TaskEnv
from et_core.envs.pushing import PushingEnv
from et_core.envs.transport import TransportEnv
from et_core.heuristics import pushing_heuristic, transport_heuristic


@dataclass(frozen=True)
class Task:
    """Everything the core needs to know about one task."""

    name: str
    """The ``task`` key of its configs."""
    config_class: type
    """The config schema (a frozen dataclass of ``et_core.config``)."""
    env_class: type[TaskEnv]
    """The batched environment."""
    heuristic: Callable[[Any], torch.Tensor]
    """The scripted controller: ``env -> (B, N, A)`` actions (privileged state, no requests)."""
    trainer_defaults: dict[str, Any] = field(default_factory=dict)
    """``MADDPGConfig`` values of the paper's table for this task (batch and buffer sizes)."""
    env_options: tuple[str, ...] = ()
    """Keyword options of ``make_env`` that this env accepts (e.g. ``compile``)."""


TASKS: dict[str, Task] = {
    "transport": Task(
        "transport",
        TransportConfig,
        TransportEnv,
        transport_heuristic,
        {"batch_size": 256, "buffer_size": 1_000_000},  # Table I
    ),
    "pushing": Task(
        "pushing",
        PushingConfig,
        PushingEnv,
        pushing_heuristic,
        {"batch_size": 4096, "buffer_size": 2_000_000},  # Table II
        env_options=("compile",),
    ),
}


def task_named(name: str) -> Task:
    """The registry entry of task ``name``; a ValueError naming the known tasks otherwise."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known: {', '.join(TASKS)}")
    return TASKS[name]


__all__ = ["TASKS", "Task", "task_named"]
