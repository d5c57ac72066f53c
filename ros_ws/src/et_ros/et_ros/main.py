"""The Jazzy shutdown idiom, once for every node's ``main()``."""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Iterable

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

_signalled: list[int] = []
"""The signals received: a RuntimeError after one is the interrupted spin, not a fault."""


def _interrupt(signum, frame) -> None:
    # The KeyboardInterrupt may land inside rclpy's C++ take of a message, which pybind11 then
    # reports as RuntimeError("Unable to convert call argument ..."): remember the signal.
    _signalled.append(signum)
    raise KeyboardInterrupt


def run_nodes(
    label: str,
    make_nodes: Callable[[], Iterable[Node]],
    args: list[str] | None = None,
    on_exit: Callable[[Node], None] | None = None,
) -> None:
    """Init rclpy, spin the nodes ``make_nodes()`` builds, exit cleanly; never returns.

    SIGINT and SIGTERM end the spin (rclpy's own handler would shut the context down before
    ``on_exit`` could, e.g., send a robot its final zero command); ``on_exit(node)`` runs for
    every node before it is destroyed (``rclpy.ok()`` tells whether it may still publish). A ``ValueError`` (a bad parameter, config or
    policy file) is one line ``<label>: <reason>`` on stderr and exit code 2; a message taken
    while a signal shuts the context down ("Unable to convert call argument") is not an error.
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
        executor.spin()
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
