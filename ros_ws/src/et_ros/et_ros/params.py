"""A node's parameters declared from its contract (``et_core.contract``): each with a
descriptor (description with unit and allowed values, range), read-only because every node
reads its parameters once, at start-up (a change at run time would do nothing)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from et_core.contract import Spec, specs
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

C = TypeVar("C")


def declare(
    node: Node, contract: type[C], derived: dict[str, Callable[[dict[str, Any]], Any]] | None = None
) -> C:
    """Declare every parameter of ``contract`` on ``node``, in field order, and return their
    values as a (frozen) ``contract``. ``derived[name](values)``: the default of a parameter
    whose default follows from those declared before it (``values``: name -> value so far).
    rclpy refuses a value outside a range or of the wrong type; a value outside the choices is
    a ValueError of one line naming the parameter and the allowed values (both: exit 2 in
    ``et_ros.main.run_nodes``)."""
    derived = derived or {}
    values: dict[str, Any] = {}
    for s in specs(contract):
        default = derived[s.name](values) if s.derived else s.default
        if isinstance(default, tuple):
            default = list(default)
        value = node.declare_parameter(s.name, default, descriptor(s)).value
        values[s.name] = tuple(value) if isinstance(value, (list, tuple)) else value
        s.check(values[s.name])
    return contract(**values)


def descriptor(s: Spec) -> ParameterDescriptor:
    """``s``'s ROS descriptor (what ``ros2 param describe`` shows)."""
    d = ParameterDescriptor(description=s.text(), read_only=True)
    if s.choices:
        d.additional_constraints = f"one of {', '.join(map(str, s.choices))}"
    if s.low is not None or s.high is not None:
        if s.kind is int:
            d.integer_range = [
                IntegerRange(
                    from_value=int(s.low if s.low is not None else -(2**63)),
                    to_value=int(s.high if s.high is not None else 2**63 - 1),
                    step=0,
                )
            ]
        else:
            d.floating_point_range = [
                FloatingPointRange(
                    from_value=float(s.low if s.low is not None else -1e308),
                    to_value=float(s.high if s.high is not None else 1e308),
                    step=0.0,
                )
            ]
    return d
