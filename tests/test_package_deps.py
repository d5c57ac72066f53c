"""Every ROS package declares what its code imports (so `rosdep install` completes a robot)."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "ros_ws" / "src"
PYTHON_PACKAGES = ["et_core", "et_ros", "et_sim", "et_server", "et_agent", "et_graph"]

# Import name -> rosdep key. Keys follow rosdep's conventions: python3-<name> for Python
# packages in the Ubuntu/ROS archives, python3-<name>-pip for those only on PyPI.
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "torch": "python3-torch",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "pymunk": "python3-pymunk-pip",
    "mcap": "python3-mcap-pip",
    "mcap_ros2": "python3-mcap-ros2-support-pip",
    "zstandard": "python3-zstandard",
    "ray": "python3-ray-pip",
    "rosbags": "python3-rosbags-pip",
}
# ROS packages are their own keys.
ROS_PREFIXES = (
    "rclpy",
    "ament_index_python",
    "builtin_interfaces",
    "rosgraph_msgs",
    "et_",
    "launch",  # launch, launch_ros (the launch files)
)
ROS_SUFFIXES = ("_msgs", "_srvs", "_interfaces")


def imported_modules(package: str) -> set[str]:
    """Top-level modules imported anywhere in ``package`` (function-level imports included),
    its launch files too."""
    found = set()
    sources = [*(SRC / package / package).rglob("*.py"), *(SRC / package / "launch").glob("*.py")]
    for path in sources:
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                found |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return found - set(sys.stdlib_module_names) - {package, "__future__"}


def declared_keys(package: str) -> set[str]:
    root = ET.parse(SRC / package / "package.xml").getroot()
    tags = ("depend", "exec_depend", "build_export_depend")
    return {element.text.strip() for tag in tags for element in root.iter(tag)}


def rosdep_key(module: str) -> str | None:
    if module in ROSDEP_KEYS:
        return ROSDEP_KEYS[module]
    if module.startswith(ROS_PREFIXES) or module.endswith(ROS_SUFFIXES):
        return module
    return None


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_package_xml_declares_every_import(package):
    modules = imported_modules(package)
    unknown = sorted(m for m in modules if rosdep_key(m) is None)
    assert not unknown, f"{package} imports {unknown}: add their rosdep keys to ROSDEP_KEYS"
    missing = sorted({rosdep_key(m) for m in modules} - declared_keys(package))
    assert not missing, f"{package}/package.xml does not declare {missing}"


def test_the_agent_package_needs_no_training_stack():
    """A robot runs et_agent without torch, pymunk or matplotlib (et_core.runtime)."""
    agent = imported_modules("et_agent")
    assert not agent & {"torch", "pymunk", "matplotlib"}, agent
