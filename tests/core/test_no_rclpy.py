"""et_core is the ROS-free core: it imports and runs with rclpy made unimportable."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import et_core

CODE = """
import sys
sys.modules['rclpy'] = None  # any 'import rclpy' now raises ImportError
import importlib, pkgutil, et_core
for info in pkgutil.walk_packages(et_core.__path__, 'et_core.'):
    importlib.import_module(info.name)
from et_core.tasks import heuristic_for, make_env
from et_core.rollout import run_episodes
env = make_env('pushing', 2, comm_mode='high')
batch = run_episodes(env, heuristic_for(env), [0, 1])
assert int(batch.comm_cost[0]) == 8100
assert not any(name.startswith('rclpy') for name in sys.modules if sys.modules[name] is not None)
print('ok')
"""


def test_core_imports_and_runs_without_rclpy():
    result = subprocess.run(
        [sys.executable, "-c", CODE], capture_output=True, text=True, timeout=120, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("ok")


def test_no_source_file_mentions_rclpy():
    root = Path(et_core.__file__).resolve().parent
    offenders = [p.name for p in root.rglob("*.py") if "rclpy" in p.read_text()]
    assert offenders == []
