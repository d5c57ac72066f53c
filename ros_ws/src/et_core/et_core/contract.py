"""Parameter contracts: a node's parameters as one frozen dataclass, free of ROS.

Each field is a :func:`param`: its default (written nowhere else), a description, a unit, a
range or the allowed values. The node declares its parameters from it (``et_ros.params``), the
orchestrator's bring-up checks what it sets against it (:func:`checked`), the launch file's
params file is written from it (:func:`defaults`) and ``agent_group``'s flags are generated
from it (:func:`add_flags`). Only the standard library: the robot profile imports this.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

ROS_BUILTIN = frozenset({"use_sim_time"})
"""Parameters every ROS 2 node declares itself (no contract holds them)."""


@dataclass(frozen=True)
class Spec:
    """What a contract says about one parameter."""

    name: str
    default: Any
    """The default; for a ``derived`` parameter a placeholder of its type (the node computes
    the real default from the parameters before it)."""
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: tuple | None = None
    derived: str = ""
    """How the default follows from other parameters (``""``: it does not)."""

    @property
    def kind(self) -> type:
        """The parameter's type: bool, int, float, str, or tuple (a list parameter)."""
        return type(self.default) if not isinstance(self.default, list) else tuple

    def text(self) -> str:
        """The description with its unit, choices and derived default (the ROS descriptor's)."""
        text = self.description + (f" [{self.unit}]" if self.unit else "")
        if self.choices:
            text += f"; one of {', '.join(map(str, self.choices))}"
        if self.derived:
            text += f" (default: {self.derived})"
        return text

    def check(self, value: Any) -> Any:
        """``value`` if this parameter may take it; else a ValueError of one line that names
        the parameter (and the allowed values)."""
        if self.choices is not None and value not in self.choices:
            raise ValueError(
                f"parameter {self.name} must be one of {list(self.choices)}, got {value!r}"
            )
        if not _is_kind(value, self.kind):
            raise ValueError(f"parameter {self.name} must be a {self.kind.__name__}, got {value!r}")
        if self.low is not None and value < self.low or self.high is not None and value > self.high:
            raise ValueError(
                f"parameter {self.name} must be in [{self.low}, {self.high}], got {value!r}"
            )
        return value


def _is_kind(value: Any, kind: type) -> bool:
    if kind is bool:
        return isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind is float:  # an integral YAML or launch value is a float parameter's value too
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind is tuple:
        return isinstance(value, (list, tuple))
    return isinstance(value, kind)


def param(
    default: Any,
    description: str,
    *,
    unit: str = "",
    low: float | None = None,
    high: float | None = None,
    choices: Iterable | None = None,
    derived: str = "",
) -> Any:
    """A contract field: ``default`` (a tuple for a list parameter) and what it means."""
    if isinstance(default, list):
        raise TypeError("a list default must be a tuple (contracts are frozen)")
    metadata = {
        "description": description,
        "unit": unit,
        "low": low,
        "high": high,
        "choices": tuple(choices) if choices is not None else None,
        "derived": derived,
    }
    return dataclasses.field(default=default, metadata=metadata)


def specs(contract: type) -> Iterator[Spec]:
    """Every parameter of ``contract`` (a dataclass of :func:`param` fields), in field order."""
    for f in dataclasses.fields(contract):
        yield Spec(name=f.name, default=f.default, **f.metadata)


def spec(contract: type, name: str) -> Spec:
    """Parameter ``name`` of ``contract``; a ValueError naming the contract if it has none."""
    for s in specs(contract):
        if s.name == name:
            return s
    raise ValueError(f"{contract.__name__} has no parameter {name!r}")


def default(contract: type, name: str) -> Any:
    """The default of parameter ``name``: what every other place that needs it reads."""
    return spec(contract, name).default


def checked(contract: type, values: dict[str, Any]) -> dict[str, Any]:
    """``values`` (parameter name -> value, e.g. a node's bring-up parameters), each checked
    against ``contract``: an unknown name or a refused value is a ValueError."""
    for name, value in values.items():
        if name not in ROS_BUILTIN:
            spec(contract, name).check(value)
    return dict(values)


def defaults(contract: type, exclude: Iterable[str] = ()) -> dict[str, Any]:
    """Every parameter's default (lists as lists), except ``exclude`` and derived ones: a
    params file's ``ros__parameters``."""
    skip = set(exclude)
    return {
        s.name: list(s.default) if isinstance(s.default, tuple) else s.default
        for s in specs(contract)
        if s.name not in skip and not s.derived
    }


def _flag_type(s: Spec):
    if s.kind is bool:
        return lambda text: {"true": True, "false": False}[text.lower()]
    if s.kind is tuple:
        return type(s.default[0]) if s.default else str
    return s.kind


def add_flags(
    parser: argparse.ArgumentParser,
    contract: type,
    exclude: Iterable[str] = (),
    required: Iterable[str] = (),
) -> None:
    """One ``--name-with-dashes`` flag per parameter of ``contract`` but ``exclude`` (and the
    derived ones), described with its default; a list parameter takes several values. A flag
    not given is absent from the parsed namespace (the node then declares the contract's
    default itself, and a ``--ros-args -p`` value still applies). Choices and ranges are
    checked by the node (one line, exit 2), not by argparse."""
    skip, needed = set(exclude), set(required)
    for s in specs(contract):
        if s.name in skip or s.derived:
            continue
        parser.add_argument(
            "--" + s.name.replace("_", "-"),
            dest=s.name,
            type=_flag_type(s),
            nargs="+" if s.kind is tuple else None,
            default=argparse.SUPPRESS,
            required=s.name in needed,
            help=f"{s.text()} (default: {list(s.default) if s.kind is tuple else s.default!r})",
        )


__all__ = [
    "ROS_BUILTIN",
    "Spec",
    "add_flags",
    "checked",
    "default",
    "defaults",
    "param",
    "spec",
    "specs",
]
