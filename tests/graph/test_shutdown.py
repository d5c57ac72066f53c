"""The shared node main() (et_ros.main.run_nodes): a signal that lands inside rclpy's C++ take
of a message surfaces as pybind11's RuntimeError; that is a clean stop (rc 0, the exit hook
run), while the same RuntimeError without a signal is a fault (rc 1, traceback). A teardown that hangs
is ended by its watchdog."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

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


# A teardown that hangs: the watchdog ends it, naming the phase, with every thread's stack, and
# the exit code says whether the node's work (its exit hooks) was done.
HANGING = textwrap.dedent(
    """
    import sys, time
    import rclpy
    from rclpy.node import Node
    from et_ros.main import run_nodes

    MODE = sys.argv[1]

    class Ready(Node):
        def __init__(self):
            super().__init__("teardown_probe")
            self.create_timer(0.05, self.tick)
            self.told = False

        def tick(self):
            if not self.told:
                print("spinning", flush=True)
                self.told = True

    def on_exit(node):
        print("exit hook started", flush=True)
        if MODE == "hook":
            time.sleep(60)

    if MODE == "middleware":
        # What a middleware that never finishes its shutdown looks like from Python.
        rclpy.try_shutdown = lambda: time.sleep(60)
    run_nodes("probe", lambda: [Ready()], on_exit=on_exit, teardown_s=1.0)
    """
)


def _start_hanging(mode: str) -> subprocess.Popen:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID="118")
    proc = subprocess.Popen(
        [sys.executable, "-c", HANGING, mode],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline().strip() == "spinning"
    return proc


def _stop(proc: subprocess.Popen, *signals: int) -> tuple[int, str, float]:
    started = time.monotonic()
    for sig in signals:
        proc.send_signal(sig)
        time.sleep(0.3)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    return proc.returncode, err, time.monotonic() - started


def test_a_hanging_exit_hook_is_ended_by_the_watchdog_with_exit_1_and_stacks():
    code, err, took_s = _stop(_start_hanging("hook"), signal.SIGINT)
    assert code == 1, err
    assert "probe: the teardown is still running the exit hooks after 1 s" in err
    assert "in on_exit" in err  # faulthandler's stack of the main thread
    assert took_s < 20  # 1 s budget, not the hook's 60 s


def test_a_middleware_that_never_shuts_down_exits_0_once_the_work_is_done():
    code, err, _ = _stop(_start_hanging("middleware"), signal.SIGINT)
    assert code == 0, err
    assert "still shutting down the middleware after 1 s; exiting with 0" in err


def test_a_second_signal_during_the_teardown_ends_it_at_once():
    code, err, _ = _stop(_start_hanging("hook"), signal.SIGINT, signal.SIGTERM)
    assert code == 1, err
    assert "a second signal (SIGTERM) while running the exit hooks" in err


def test_graph_stop_quotes_the_watchdog_line_of_a_node_log(tmp_path, capsys):
    from et_graph.graph import Graph
    from et_ros.main import WATCHDOG_MARK

    graph = Graph.__new__(Graph)  # only its logs matter here
    line = f"et_sim: the teardown is still destroying the nodes after 8 s; exiting with 0 {WATCHDOG_MARK}"
    (tmp_path / "sim.log").write_text(
        f"episode 3 done\n{line}\nThread 0x1 (most recent call first):\n"
    )
    (tmp_path / "server.log").write_text("a clean exit\n")
    graph.logs = {"sim": tmp_path / "sim.log", "server": tmp_path / "server.log"}
    graph._quote_watchdogs()
    quoted = capsys.readouterr().err.splitlines()
    assert quoted == [f"run_graph: sim: {line} in {tmp_path / 'sim.log'}"]
