"""Batched task environments and the factory that builds one from a task config."""

from __future__ import annotations

import torch

from et_core.config import TaskConfig, load_task_config
from et_core.envs.base import StepResult, TaskEnv
from et_core.envs.pushing import PushingEnv
from et_core.envs.transport import TransportEnv


def make_env(
    config: TaskConfig | str,
    batch_size: int,
    comm_mode: str = "event",
    device: torch.device | str = "cpu",
    dtype: torch.dtype = torch.float32,
    compile: bool = False,
) -> TaskEnv:
    """Build the batched environment of a task config (or task name / YAML path).

    ``compile=True`` compiles the pushing dynamics with ``torch.compile`` (faster at large B,
    about a minute to compile); transport has one integration step and runs eagerly.
    """
    from et_core.tasks import task_named  # the registry imports the envs: not at the top

    if isinstance(config, str):
        config = load_task_config(config)
    task = task_named(getattr(config, "task", None))
    if not isinstance(config, task.config_class):
        raise TypeError(f"not a {task.name} config: {type(config).__name__}")
    options = {"compile": compile} if "compile" in task.env_options else {}
    return task.env_class(
        config, batch_size, comm_mode=comm_mode, device=device, dtype=dtype, **options
    )


__all__ = ["PushingEnv", "StepResult", "TaskEnv", "TransportEnv", "make_env"]
