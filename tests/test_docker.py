"""What can be checked of the Docker images without a container engine: they install the same
pinned files as the bootstraps, and the robot target builds exactly the robot profile."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCKERFILE = (ROOT / "docker" / "Dockerfile").read_text()


def _stage(name: str) -> str:
    """The Dockerfile's lines from ``FROM ... AS name`` to the next ``FROM``."""
    match = re.search(
        rf"^FROM \S+ AS {name}\n(.*?)(?=^FROM |\Z)", DOCKERFILE, re.MULTILINE | re.DOTALL
    )
    assert match, f"no stage {name}"
    return match.group(1)


def _pip_files(text: str) -> set[tuple[str, str]]:
    return set(re.findall(r"(-[rc]) (requirements/[\w.-]+\.txt)", text))


def test_the_full_image_installs_base_with_the_development_lock():
    assert _pip_files(_stage("build")) >= {
        ("-r", "requirements/base.txt"),
        ("-c", "requirements/lock-dev.txt"),
    }
    bootstrap = (ROOT / "scripts" / "bootstrap.sh").read_text()
    assert "-c requirements/lock-dev.txt" in bootstrap


def test_the_robot_image_is_the_robot_profile():
    robot = _stage("robot")
    assert _pip_files(robot) == {
        ("-r", "requirements/robot.txt"),
        ("-c", "requirements/lock-robot.txt"),
    }
    lines = (ROOT / "requirements" / "robot.txt").read_text().splitlines()
    assert not [line for line in lines if line.startswith(("torch", "pymunk", "matplotlib"))]
    bootstrap = (ROOT / "scripts" / "bootstrap_robot.sh").read_text()
    assert (
        "-r requirements/robot.txt" in bootstrap and "-c requirements/lock-robot.txt" in bootstrap
    )
    profile = re.search(r"^PACKAGES=\(([^)]*)\)", bootstrap, re.MULTILINE).group(1).split()
    built = re.search(r"--packages-select ([\w ]+?) \\$", robot, re.MULTILINE).group(1).split()
    assert built == profile
    for file in re.findall(r"COPY (requirements/\S+)", DOCKERFILE):
        assert (ROOT / file).is_file(), file
