"""The Jazzy shutdown idiom, once for every node's ``main()``."""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable, Iterable

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

_signalled: list[int] = []
"""The signals received: the spin loop ends once there is one (and a RuntimeError after one is
the context going down under the spin, not a fault)."""


SPIN_PERIOD_S = 0.1
"""The longest a signal waits for the spin to notice it [s]."""


def _interrupt(signum, frame) -> None:
    # Only note it: the spin loop ends after the callback at hand. (Raising KeyboardInterrupt
    # here could land inside rclpy's take of a message, losing it, which pybind11 then reported
    # as RuntimeError("Unable to convert call argument ...").)
    _signalled.append(signum)


def run_nodes(
    label: str,
    make_nodes: Callable[[], Iterable[Node]],
    args: list[str] | None = None,
    on_exit: Callable[[Node], None] | None = None,
    drain_s: float = 0.0,
) -> None:
    """Init rclpy, spin the nodes ``make_nodes()`` builds, exit cleanly; never returns.

    SIGINT and SIGTERM end the spin (rclpy's own handler would shut the context down before
    ``on_exit`` could, e.g., send a robot its final zero command); ``on_exit(node)`` runs for
    every node before it is destroyed (``rclpy.ok()`` tells whether it may still publish). A ``ValueError`` (a bad parameter, config or
    policy file) is one line ``<label>: <reason>`` on stderr and exit code 2. ``drain_s``: after
    the signal, go on taking what has already arrived for this long [s] (the recorder: what was
    sent before the stop is written); 0 for a node that must not act after it (an agent).
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    nodes: list[Node] = []
    code = 0
    try:
        executor = SingleThreadedExecutor()
        for node in make_nodes():
            nodes.append(node)
            executor.add_node(node)
        while not _signalled and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
        deadline = time.monotonic() + drain_s
        while time.monotonic() < deadline and rclpy.ok():
            executor.spin_once(timeout_sec=0.01)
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
        for node in nodes:
            if on_exit is not None:
                on_exit(node)
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)
