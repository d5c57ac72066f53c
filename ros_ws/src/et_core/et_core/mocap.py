"""Velocity estimation from motion-capture poses (as the paper's demo did).

A :class:`PoseTrack` keeps the last few stamped planar poses of one body and estimates its
velocity and yaw rate by a least-squares line through the newest ``window`` samples
(``window = 2`` is the plain finite difference). Yaw is unwrapped as samples arrive.

Every sample is checked first (:class:`PoseRejected` names one of :data:`REJECTION_REASONS`):
non-finite values, a negative stamp, a quaternion that is not a unit one, a stamp too far ahead
of the receiver's clock, a stamp older than the last accepted one, a jump no body can make
(:class:`et_core.config.MocapConfig`). A single bad sample cannot freeze a track: when
``reseed_after`` consecutive rejected samples (out of order or jumps) agree with each other,
the last accepted sample was the bad one, and the track restarts from them.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from et_core.config import MocapConfig

REJECTION_REASONS = (
    "non-finite",
    "negative stamp",
    "bad quaternion",
    "future stamp",
    "out of order",
    "jump",
)
"""Why a pose sample is rejected, as counted and published per body."""


class PoseRejected(ValueError):
    """A pose sample that is not used; ``reason`` is one of :data:`REJECTION_REASONS`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


POSE_RELIABILITY_CHOICES = ("best_effort", "reliable")
DEFAULT_POSE_RELIABILITY = "best_effort"
"""What vrpn_mocap offers; reliable only against a reliable publisher."""
"""Mocap pose QoS reliability, as the simulator, the servers and the orchestrator spell it:
``best_effort`` is what vrpn_mocap offers and matches any publisher."""


class PoseTrack:
    """Stamped planar poses of one body: ``add(t, x, y, yaw)``, then ``estimate()``."""

    def __init__(
        self, window: int = 2, history: int = 16, limits: MocapConfig | None = None
    ) -> None:
        if window < 2:
            raise ValueError(f"window must be >= 2 samples, got {window}")
        self.window = window
        self.limits = limits or MocapConfig()
        self._samples: deque[tuple[float, float, float, float]] = deque(maxlen=max(history, window))
        self._rejected: list[tuple[float, float, float, float]] = []
        """Consecutive samples rejected as out of order or jumps (the reseed candidates)."""
        self.reseeds = 0

    def add(
        self,
        stamp_s: float,
        x: float,
        y: float,
        yaw: float,
        now_s: float | None = None,
        quaternion_norm: float = 1.0,
    ) -> None:
        """Add a pose, or raise :class:`PoseRejected` (the track keeps its old poses).

        ``now_s``: the receiver's clock on the stamps' time base (None: not checked);
        ``quaternion_norm``: the norm of the quaternion the yaw came from."""
        limits = self.limits
        if not all(math.isfinite(v) for v in (stamp_s, x, y, yaw, quaternion_norm)):
            raise PoseRejected("non-finite", f"non-finite pose ({x}, {y}, {yaw}) at t = {stamp_s}")
        if stamp_s < 0:
            raise PoseRejected("negative stamp", f"negative stamp {stamp_s} s")
        if abs(quaternion_norm - 1.0) > limits.quaternion_tolerance:
            raise PoseRejected("bad quaternion", f"quaternion norm {quaternion_norm:.3g}, not 1")
        if now_s is not None and stamp_s > now_s + limits.max_stamp_ahead_s:
            raise PoseRejected(
                "future stamp", f"stamp {stamp_s:.3f} s is {stamp_s - now_s:.3f} s ahead of now"
            )
        sample = (stamp_s, x, y, yaw)
        if self._samples:
            problem = self._implausible(self._samples[-1], sample)
            if problem is not None:
                self._reject_or_reseed(sample, *problem)
                return
        self._rejected.clear()
        self._append(sample)

    def _implausible(self, last, sample) -> tuple[str, str] | None:
        """``(reason, message)`` if ``sample`` cannot follow ``last``, else None."""
        last_t, last_x, last_y, _ = last
        stamp_s, x, y, _ = sample
        if stamp_s < last_t:
            return "out of order", f"pose stamp {stamp_s:.4f} s is older than {last_t:.4f} s"
        distance = math.hypot(x - last_x, y - last_y)
        allowed = self.limits.max_body_speed_mps * (stamp_s - last_t) + self.limits.jump_slack_m
        if distance > allowed:
            return (
                "jump",
                f"moved {distance:.3g} m in {stamp_s - last_t:.3f} s (allowed {allowed:.3g} m)",
            )
        return None

    def _reject_or_reseed(self, sample, reason: str, message: str) -> None:
        """Keep ``sample`` as a reseed candidate; restart the track from the candidates when
        ``reseed_after`` of them agree with each other (the last accepted sample was the bad
        one), otherwise reject it."""
        candidates = self._rejected
        if candidates and self._implausible(candidates[-1], sample) is not None:
            candidates.clear()  # the candidates disagree: start collecting again
        candidates.append(sample)
        if len(candidates) >= self.limits.reseed_after:
            self._samples.clear()
            for candidate in candidates:
                self._append(candidate)
            candidates.clear()
            self.reseeds += 1
            return
        raise PoseRejected(reason, message)

    def _append(self, sample: tuple[float, float, float, float]) -> None:
        stamp_s, x, y, yaw = sample
        if self._samples:
            last_t, _, _, last_yaw = self._samples[-1]
            if stamp_s == last_t:
                self._samples.pop()  # the same instant again: keep the newer copy
                last_yaw = self._samples[-1][3] if self._samples else yaw
            # Unwrap: keep yaw continuous so differences are small.
            yaw = last_yaw + math.remainder(yaw - last_yaw, 2 * math.pi)
        self._samples.append((stamp_s, x, y, yaw))

    @property
    def last_stamp(self) -> float | None:
        return self._samples[-1][0] if self._samples else None

    def history(self) -> list[tuple[float, float, float, float]]:
        """The ``window`` newest accepted samples ``(stamp_s, x_m, y_m, yaw_rad)``, oldest
        first: what :meth:`estimate` uses, so a restarted receiver can resume from them."""
        return list(self._samples)[-self.window :]

    def clear(self) -> None:
        self._samples.clear()
        self._rejected.clear()

    def estimate(self, until_s: float | None = None) -> tuple[np.ndarray, float, np.ndarray, float]:
        """``(xy (2,), yaw, velocity (2,), yaw_rate)`` at the newest sample (``until_s``: the
        newest stamped at or before it, with 0.5 us of slack; samples kept: ``history``).

        With a single sample the velocities are zero.
        """
        samples = list(self._samples)
        if until_s is not None:
            samples = [s for s in samples if s[0] <= until_s + 5e-7]
        if not samples:
            raise ValueError("no pose received yet" if not self._samples else "no pose so early")
        _t, x, y, yaw = samples[-1]
        recent = np.asarray(samples[-self.window :])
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
