"""Batched task environments and the factory that builds one from a task config."""

from __future__ import annotations

import torch

from et_core.config import PushingConfig, TaskConfig, TransportConfig, load_task_config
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
    if isinstance(config, str):
        config = load_task_config(config)
    if isinstance(config, PushingConfig):
        return PushingEnv(
            config, batch_size, comm_mode=comm_mode, device=device, dtype=dtype, compile=compile
        )
    if isinstance(config, TransportConfig):
        return TransportEnv(config, batch_size, comm_mode=comm_mode, device=device, dtype=dtype)
    raise TypeError(f"not a task config: {type(config).__name__}")


__all__ = ["PushingEnv", "StepResult", "TaskEnv", "TransportEnv", "make_env"]
