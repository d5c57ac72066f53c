"""The shared node main() (et_ros.main.run_nodes): a signal that lands inside rclpy's C++ take
of a message surfaces as pybind11's RuntimeError; that is a clean stop (rc 0, the exit hook
run), while the same RuntimeError without a signal is a fault (rc 1, traceback)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

NODE = textwrap.dedent(
    """
    import signal, sys
    from rclpy.node import Node
    from et_ros.main import run_nodes

    SIGNALLED = sys.argv[1] == "signal"

    class Faulty(Node):
        def __init__(self):
            super().__init__("shutdown_probe")
            self.create_timer(0.05, self.tick)

        def tick(self):
            # What a SIGINT arriving inside take_message looks like after pybind11 converts it.
            if SIGNALLED:
                try:
                    signal.raise_signal(signal.SIGINT)
                except KeyboardInterrupt:
                    pass
            raise RuntimeError("Unable to convert call argument '0' to Python object")

    run_nodes("probe", lambda: [Faulty()], on_exit=lambda node: print("exit hook ran"))
    """
)


def _run(mode: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID="117")
    return subprocess.run(
        [sys.executable, "-c", NODE, mode],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def test_a_signal_inside_a_message_take_is_a_clean_stop():
    done = _run("signal")
    assert done.returncode == 0, done.stderr
    assert "exit hook ran" in done.stdout
    assert "Traceback" not in done.stderr


def test_the_same_error_without_a_signal_is_a_fault():
    done = _run("fault")
    assert done.returncode == 1
    assert "Unable to convert call argument" in done.stderr
    assert "exit hook ran" in done.stdout
