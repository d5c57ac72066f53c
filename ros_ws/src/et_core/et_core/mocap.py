"""Velocity estimation from motion-capture poses (as the paper's demo did).

A :class:`PoseTrack` keeps the last few stamped planar poses of one body and estimates its
velocity and yaw rate by a least-squares line through the newest ``window`` samples
(``window = 2`` is the plain finite difference). Yaw is unwrapped as samples arrive.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

POSE_RELIABILITY_CHOICES = ("best_effort", "reliable")
"""Mocap pose QoS reliability, as the simulator, the servers and the orchestrator spell it:
``best_effort`` is what vrpn_mocap offers and matches any publisher."""


class PoseTrack:
    """Stamped planar poses of one body: ``add(t, x, y, yaw)``, then ``estimate()``."""

    def __init__(self, window: int = 2, history: int = 16) -> None:
        if window < 2:
            raise ValueError(f"window must be >= 2 samples, got {window}")
        self.window = window
        self._samples: deque[tuple[float, float, float, float]] = deque(maxlen=max(history, window))

    def add(self, stamp_s: float, x: float, y: float, yaw: float) -> None:
        """Add a pose; raises ValueError on a non-finite value or a stamp older than the last."""
        if not all(math.isfinite(v) for v in (stamp_s, x, y, yaw)):
            raise ValueError(f"non-finite pose ({x}, {y}, {yaw}) at t = {stamp_s}")
        if self._samples:
            last_t, _, _, last_yaw = self._samples[-1]
            if stamp_s < last_t:
                raise ValueError(f"pose stamp {stamp_s:.4f} s is older than {last_t:.4f} s")
            if stamp_s == last_t:
                self._samples.pop()  # the same instant again: keep the newer copy
                last_yaw = self._samples[-1][3] if self._samples else yaw
            # Unwrap: keep yaw continuous so differences are small.
            yaw = last_yaw + math.remainder(yaw - last_yaw, 2 * math.pi)
        self._samples.append((stamp_s, x, y, yaw))

    @property
    def last_stamp(self) -> float | None:
        return self._samples[-1][0] if self._samples else None

    def clear(self) -> None:
        self._samples.clear()

    def estimate(self) -> tuple[np.ndarray, float, np.ndarray, float]:
        """``(xy (2,), yaw, velocity (2,), yaw_rate)`` at the newest sample.

        With a single sample the velocities are zero.
        """
        if not self._samples:
            raise ValueError("no pose received yet")
        _t, x, y, yaw = self._samples[-1]
        recent = np.asarray(list(self._samples)[-self.window :])
        if len(recent) < 2:
            return np.array([x, y]), yaw, np.zeros(2), 0.0
        dt = recent[:, 0] - recent[:, 0].mean()
        denom = float((dt * dt).sum())
        if denom <= 0:
            return np.array([x, y]), yaw, np.zeros(2), 0.0
        slopes = (dt[:, None] * (recent[:, 1:] - recent[:, 1:].mean(axis=0))).sum(axis=0) / denom
        return np.array([x, y]), yaw, slopes[:2].copy(), float(slopes[2])


def yaw_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> float:
    """Yaw [rad] of a rotation quaternion (rotation about z)."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)
