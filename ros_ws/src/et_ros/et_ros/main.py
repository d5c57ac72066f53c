"""The Jazzy shutdown idiom, once for every node's ``main()``."""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

_signalled: list[int] = []
"""The signals received: the spin loop ends once there is one (and a RuntimeError after one is
the context going down under the spin, not a fault)."""


SPIN_PERIOD_S = 0.1
"""The longest a signal waits for the spin to notice it [s]."""


TEARDOWN_S = 8.0
"""How long the teardown after a signal (exit hooks, node and middleware destruction) may take,
on top of ``drain_s``, before the watchdog ends the process [s]. Under the 10 s that
``et_graph.Graph.stop`` grants a SIGINT, so a stuck teardown leaves its stacks in the node's log
instead of being SIGKILLed without a word (CI: a simulator stayed up through SIGINT and SIGTERM
after its last episode)."""

LAST_RESORT_S = 2.0
"""After the watchdog's time, faulthandler (a C thread that needs no GIL) dumps the stacks and
exits 1 in case the watchdog thread cannot run because a C call holds the GIL [s]."""


WATCHDOG_MARK = "(stacks below)"
"""Ends the one line the watchdog writes before the stacks (``et_graph.Graph.stop`` quotes it)."""


class TeardownWatchdog:
    """Where the teardown after a signal is, and the timer that ends it if it gets stuck.

    ``arm()`` (once, from the first signal) starts a daemon thread: if the process is
    still alive ``budget_s`` later it prints one line naming the phase, dumps every thread's stack
    to stderr and exits: 0 once the exit hooks have run (only the middleware's teardown was left:
    nothing of the node's work is lost), 1 before (a hook or a callback hung). A second signal
    during the teardown does the same at once.
    """

    WORK_DONE = ("destroying the nodes", "shutting down the middleware")
    """The phases after which the node's own work (exit hooks included) is complete."""

    def __init__(self, label: str, budget_s: float) -> None:
        self.label = label
        self.budget_s = budget_s
        self.phase = "spinning"
        self.armed = False

    def arm(self) -> None:
        if self.armed:
            return
        self.armed = True
        faulthandler.dump_traceback_later(self.budget_s + LAST_RESORT_S, exit=True)
        threading.Thread(target=self._expire_after, args=(self.budget_s,), daemon=True).start()

    def _expire_after(self, budget_s: float) -> None:
        time.sleep(budget_s)
        self.end(f"the teardown is still {self.phase} after {budget_s:g} s")

    def end(self, why: str) -> None:
        """Dump the stacks and exit now (the exit code says whether the work was done)."""
        code = 0 if self.phase in self.WORK_DONE else 1
        print(
            f"{self.label}: {why}; exiting with {code} {WATCHDOG_MARK}", file=sys.stderr, flush=True
        )
        faulthandler.dump_traceback(all_threads=True)
        sys.stderr.flush()
        os._exit(code)


_watchdog = TeardownWatchdog("node", TEARDOWN_S)


def _interrupt(signum, frame) -> None:
    # Only note it: the spin loop ends after the callback at hand. (Raising KeyboardInterrupt
    # here could land inside rclpy's take of a message, losing it, which pybind11 then reported
    # as RuntimeError("Unable to convert call argument ...").)
    if _signalled:
        _watchdog.end(f"a second signal ({signal.Signals(signum).name}) while {_watchdog.phase}")
    _signalled.append(signum)
    _watchdog.arm()


EXECUTORS: dict[str, Callable[[], Executor]] = {
    "single": SingleThreadedExecutor,
    "events": EventsExecutor,
}
"""The executors a node may spin in. ``events``: rclpy's EventsExecutor (Jazzy, experimental),
which takes messages and runs timers in C++: a raw subscription costs about a third of the CPU
per message that it costs in the SingleThreadedExecutor (scripts/bench_executors.py)."""


def run_nodes(
    label: str,
    make_nodes: Callable[[], Iterable[Node]],
    args: list[str] | None = None,
    on_exit: Callable[[Node], None] | None = None,
    drain_s: float = 0.0,
    teardown_s: float = TEARDOWN_S,
    executor: str = "single",
) -> None:
    """Init rclpy, spin the nodes ``make_nodes()`` builds, exit cleanly; never returns.

    SIGINT and SIGTERM end the spin (rclpy's own handler would shut the context down before
    ``on_exit`` could, e.g., send a robot its final zero command); ``on_exit(node)`` runs for
    every node before it is destroyed (``rclpy.ok()`` tells whether it may still publish). A ``ValueError`` (a bad parameter, config or
    policy file) is one line ``<label>: <reason>`` on stderr and exit code 2. ``drain_s``: after
    the signal, go on taking what has already arrived for this long [s] (the recorder: what was
    sent before the stop is written); 0 for a node that must not act after it (an agent).
    ``teardown_s``: the time the rest of the teardown gets before ``TeardownWatchdog`` ends the
    process [s]; a second signal ends it at once.
    """
    _watchdog.label, _watchdog.budget_s = label, drain_s + teardown_s
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    nodes: list[Node] = []
    code = 0
    try:
        spinner = EXECUTORS[executor]()
        for node in make_nodes():
            nodes.append(node)
            spinner.add_node(node)
        while not _signalled and rclpy.ok():
            spinner.spin_once(timeout_sec=SPIN_PERIOD_S)
        _watchdog.phase = "draining"
        deadline = time.monotonic() + drain_s
        while time.monotonic() < deadline and rclpy.ok():
            spinner.spin_once(timeout_sec=0.01)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok() and not _signalled:
            raise
    except (ValueError, ParameterException, InvalidParameterTypeException) as error:
        # (rclpy refuses a parameter outside its descriptor's range, or of the wrong type)
        print(f"{label}: {error}", file=sys.stderr)
        code = 2
    finally:
        _watchdog.phase = "running the exit hooks"
        if on_exit is not None:
            for node in nodes:
                on_exit(node)
        _watchdog.phase = "destroying the nodes"
        for node in nodes:
            node.destroy_node()
        _watchdog.phase = "shutting down the middleware"
        rclpy.try_shutdown()
    sys.exit(code)
