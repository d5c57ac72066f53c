"""Shared fixtures: the real task configs, shrunk where a test needs less."""

from __future__ import annotations

import pytest
import torch
from et_core.config import load_task_config


@pytest.fixture(autouse=True)
def _single_thread():
    # Small tensors: one intra-op thread is faster and keeps the suite's timing stable.
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture
def pushing():
    return load_task_config("pushing")


@pytest.fixture
def transport():
    return load_task_config("transport")
