"""Small planar geometry helpers on batched tensors."""

from __future__ import annotations

import math

import torch


def wrap_angle(angle: torch.Tensor) -> torch.Tensor:
    """Wrap angles [rad] to [-pi, pi)."""
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


def rotate(x: torch.Tensor, y: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor):
    """Rotate the vector (x, y) by the angle whose cosine and sine are given."""
    return cos * x - sin * y, sin * x + cos * y


def to_frame(x: torch.Tensor, y: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor):
    """Express the world vector (x, y) in a frame rotated by the given angle (inverse rotation)."""
    return cos * x + sin * y, -sin * x + cos * y
