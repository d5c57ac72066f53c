"""The communication modes as one registry (no torch, no ROS: the agent nodes use it too).

``event``: the policy chooses what to receive (eqs. 2-3) and pays for it in its reward (eq. 5);
the fixed schedules receive everything at the steps :meth:`CommMode.exchanges_at` names and
nothing otherwise. The batched simulator, the agent nodes and the results page all ask this
registry, so a mode is one entry here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class CommMode:
    """One communication mode."""

    name: str
    learned: bool
    """The policy outputs c, d (its action is ``[u, c, d]``) and eq. (5) charges it; False: a
    fixed schedule, the action is ``[u]``."""
    schedule: Callable[[int, int], bool]
    """``(step, low_period_steps) -> bool``: whether everything is exchanged at control ``step``
    (a learned mode exchanges nothing by schedule)."""
    description: str

    def exchanges_at(self, step: int, low_period_steps: int) -> bool:
        """Whether the schedule exchanges every field of every agent at control ``step``."""
        return self.schedule(step, low_period_steps)


MODES: dict[str, CommMode] = {
    mode.name: mode
    for mode in (
        CommMode("event", True, lambda step, period: False, "learned event-triggered requests"),
        CommMode("high", False, lambda step, period: True, "everything, every step"),
        CommMode(
            "low",
            False,
            lambda step, period: step % period == 0,
            "everything at the steps whose start is a multiple of the low-rate period (t = 0 too)",
        ),
        CommMode("none", False, lambda step, period: False, "nothing, ever"),
    )
}

COMM_MODES: tuple[str, ...] = tuple(MODES)
"""The mode names, ``event`` first."""


def comm_mode(name: str) -> CommMode:
    """The registry entry of mode ``name``; a ValueError naming the known modes otherwise."""
    if name not in MODES:
        raise ValueError(f"unknown comm mode {name!r}; known: {', '.join(MODES)}")
    return MODES[name]


__all__ = ["COMM_MODES", "MODES", "CommMode", "comm_mode"]
