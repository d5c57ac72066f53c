"""Parameters with descriptors: a description, a range, and read-only where a change at run
time would do nothing (every node reads its parameters once, at start-up)."""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node


def described(node: Node, table: dict[str, tuple]):
    """``declare(name, default)`` with the descriptor of ``table[name]`` =
    ``(description[, low, high])``: a node keeps its calls ``p(name, default).value`` and its
    parameter descriptions in one table (a parameter missing from it is a KeyError at
    start-up, so none goes undocumented)."""

    def declare_described(name: str, default: Any):
        description, *bounds = table[name]
        low, high = (bounds + [None, None])[:2]
        descriptor = ParameterDescriptor(description=description, read_only=True)
        if low is not None or high is not None:
            _add_range(descriptor, default, low, high)
        return node.declare_parameter(name, default, descriptor)

    return declare_described


def _add_range(descriptor: ParameterDescriptor, default: Any, low, high) -> None:
    if isinstance(default, int) and not isinstance(default, bool):
        descriptor.integer_range = [
            IntegerRange(
                from_value=int(low if low is not None else -(2**63)),
                to_value=int(high if high is not None else 2**63 - 1),
                step=0,
            )
        ]
    else:
        descriptor.floating_point_range = [
            FloatingPointRange(
                from_value=float(low if low is not None else -1e308),
                to_value=float(high if high is not None else 1e308),
                step=0.0,
            )
        ]
