"""Fixtures for the graph tests: the installed nodes, a tiny trained pushing policy."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _train_tiny(out: Path, task: str, *extra: str) -> Path:
    """A real (barely trained) event-triggered policy, made by the real training CLI."""
    subprocess.run(
        [
            sys.executable,
            "-m",
            "et_core.train",
            "--task",
            task,
            "--comm-mode",
            "event",
            "--out",
            str(out),
            "--num-envs",
            "8",
            "--episodes",
            "16",
            "--buffer-size",
            "10000",
            "--eval-every",
            "0",
            "--eval-episodes",
            "0",
            "--threads",
            "1",
            "--no-progress",
            *extra,
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    return out / "policy"


@pytest.fixture(scope="session")
def tiny_pushing_policy(tmp_path_factory) -> Path:
    return _train_tiny(
        tmp_path_factory.mktemp("tiny_pushing"),
        "pushing",
        "--learning-starts",
        "200",
        "--batch-size",
        "64",
        "--seed",
        "3",
    )


@pytest.fixture(scope="session")
def tiny_pushing6_policy(tmp_path_factory) -> Path:
    """A barely trained event policy for the six-robot config pushing-6 (issue 30)."""
    return _train_tiny(
        tmp_path_factory.mktemp("tiny_pushing6"),
        "pushing-6",
        "--learning-starts",
        "200",
        "--batch-size",
        "64",
        "--seed",
        "3",
    )


@pytest.fixture(scope="session")
def tiny_transport_policy(tmp_path_factory) -> Path:
    return _train_tiny(
        tmp_path_factory.mktemp("tiny_transport"),
        "transport",
        "--learning-starts",
        "100",
        "--batch-size",
        "32",
    )


@pytest.fixture(autouse=True)
def _loopback_only():
    # Every ROS process a test starts stays on loopback (the orchestrator sets it per process).
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST"
