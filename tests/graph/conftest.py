"""Fixtures for the graph tests: the installed nodes, a tiny trained pushing policy."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))


@pytest.fixture(scope="session")
def tiny_pushing_policy(tmp_path_factory) -> Path:
    """A real (barely trained) event-triggered pushing policy, made by the real training CLI."""
    out = tmp_path_factory.mktemp("tiny_pushing")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "et_core.train",
            "--task",
            "pushing",
            "--comm-mode",
            "event",
            "--out",
            str(out),
            "--num-envs",
            "8",
            "--episodes",
            "16",
            "--learning-starts",
            "200",
            "--batch-size",
            "64",
            "--buffer-size",
            "10000",
            "--eval-every",
            "0",
            "--eval-episodes",
            "0",
            "--threads",
            "1",
            "--no-progress",
            "--seed",
            "3",
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    return out / "policy"


@pytest.fixture(scope="session")
def tiny_transport_policy(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tiny_transport")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "et_core.train",
            "--task",
            "transport",
            "--comm-mode",
            "event",
            "--out",
            str(out),
            "--num-envs",
            "8",
            "--episodes",
            "16",
            "--learning-starts",
            "100",
            "--batch-size",
            "32",
            "--buffer-size",
            "10000",
            "--eval-every",
            "0",
            "--eval-episodes",
            "0",
            "--threads",
            "1",
            "--no-progress",
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    return out / "policy"


@pytest.fixture(autouse=True)
def _loopback_only():
    # Every ROS process a test starts stays on loopback (the orchestrator sets it per process).
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST"
