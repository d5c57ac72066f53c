"""Small planar geometry helpers, for torch tensors and numpy arrays alike (no torch import:
the robot profile's server and agents use them without torch)."""

from __future__ import annotations

import math
from typing import TypeVar

Array = TypeVar("Array")
"""A torch tensor or a numpy array (the operators used here behave the same on both)."""


def wrap_angle(angle: Array) -> Array:
    """Wrap angles [rad] to [-pi, pi). (``%`` is ``torch.remainder`` on tensors and floor-mod on
    numpy arrays: the same result, sign of the divisor.)"""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def rotate(x: Array, y: Array, cos: Array, sin: Array):
    """Rotate the vector (x, y) by the angle whose cosine and sine are given."""
    return cos * x - sin * y, sin * x + cos * y


def to_frame(x: Array, y: Array, cos: Array, sin: Array):
    """Express the world vector (x, y) in a frame rotated by the given angle (inverse rotation)."""
    return cos * x + sin * y, -sin * x + cos * y


MAX_GOAL_DISTANCE_M = 100.0
"""A goal farther than this from the origin is refused: no motion-capture volume is that large,
and a far goal (1e300) would turn every observation into an overflow."""


def goal_problem(x_m: float, y_m: float) -> str | None:
    """Why ``(x_m, y_m)`` is not a usable goal, or None if it is."""
    if not (math.isfinite(x_m) and math.isfinite(y_m)):
        return f"goal must be finite, got ({x_m}, {y_m})"
    if math.hypot(x_m, y_m) > MAX_GOAL_DISTANCE_M:
        return f"goal ({x_m:g}, {y_m:g}) m is more than {MAX_GOAL_DISTANCE_M:g} m from the origin"
    return None
