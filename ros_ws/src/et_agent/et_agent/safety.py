"""Safety layer between a policy and a real robot, free of ROS (time is passed in, seconds).

Every command the policy wants goes through :meth:`SafetyLayer.filter`, which returns what may
be sent and, when it is zero, why:

- clamp to the bounds the policy was trained with, and to optional stricter limits;
- watchdog: zero when the robot's mocap pose, the server's broadcast or the server's answers
  are older than ``stale_after_s`` (0.5 s);
- e-stop, **latched**: once any source says stop, the robot stays at zero until a deliberate
  :meth:`SafetyLayer.reset_estop`, which is refused while any source still asserts stop (its
  latest message within ``estop_timeout_s`` says stop); a "released" heartbeat never releases
  it. Zero as well when every heartbeat is older than ``estop_timeout_s`` (a dead e-stop
  publisher stops the robots too), and by default that loss **latches** as well
  (``latch_on_heartbeat_loss``): a heartbeat that comes back does not drive the robots again,
  only the deliberate reset does (a flaky e-stop link must not restart robots on its own);
- geofence: zero when the robot's mocap position leaves the workspace rectangle.

The latch survives a restart of the agent when it is kept in a file (:class:`LatchFile`): an
agent restarted after a crash starts stopped if the e-stop was engaged and not reset.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class SafetyConfig:
    """Limits of the safety layer."""

    control_low: tuple[float, float]
    """Trained lower bounds of u (from the policy file)."""
    control_high: tuple[float, float]
    """Trained upper bounds of u."""
    max_speed_mps: float | None = None
    """Optional stricter bound on |u_v| [m/s]."""
    max_turn_rate_radps: float | None = None
    """Optional stricter bound on |u_omega| [rad/s]."""
    stale_after_s: float = 0.5
    """Mocap pose, broadcast and server answers older than this stop the robot [s]."""
    use_estop: bool = True
    """Require a live e-stop heartbeat (a std_msgs/Bool, False = run) to move."""
    estop_timeout_s: float = 0.5
    """An e-stop heartbeat older than this stops the robot [s]."""
    latch_on_heartbeat_loss: bool = True
    """A lost heartbeat (seen, then older than ``estop_timeout_s``) latches the e-stop: the
    robots stay stopped when it returns, until :meth:`SafetyLayer.reset_estop`. False: they
    drive again as soon as it returns."""
    workspace: tuple[float, float, float, float] | None = None
    """Geofence ``(x_min, y_min, x_max, y_max)`` [m] for the robot's mocap position."""


@dataclass
class SafetyState:
    """The latest inputs the layer judges by (seconds on the caller's clock)."""

    pose_s: float | None = None
    pose_xy: tuple[float, float] | None = None
    broadcast_s: float | None = None
    answer_s: float | None = None
    estop_s: float | None = None
    """Latest e-stop message from any source (the heartbeat)."""
    estop_engaged: bool = False
    """Latched: set by any stop message, cleared only by :meth:`SafetyLayer.reset_estop`."""
    estop_stop_s: float | None = None
    """Latest stop message from any source. (rclpy's message info carries no publisher id, so
    "a source still asserts stop" is "a stop message arrived within ``estop_timeout_s``"; an
    e-stop that asserts stop repeats it at its heartbeat rate.)"""
    estop_latched_by_loss: bool = False
    """The latch was set by a lost heartbeat, not by a stop message."""
    reasons: list[str] = field(default_factory=list)


class SafetyLayer:
    """Filters commands; keeps the latest pose, broadcast, answer and e-stop times."""

    def __init__(self, config: SafetyConfig) -> None:
        self.config = config
        low = np.array(config.control_low, dtype=float)
        high = np.array(config.control_high, dtype=float)
        if config.max_speed_mps is not None:
            low[0], high[0] = max(low[0], -config.max_speed_mps), min(high[0], config.max_speed_mps)
        if config.max_turn_rate_radps is not None:
            limit = config.max_turn_rate_radps
            low[1], high[1] = max(low[1], -limit), min(high[1], limit)
        self.low, self.high = low, high
        self.state = SafetyState()

    # ---- inputs ---------------------------------------------------------------------------
    def on_pose(self, now_s: float, x: float, y: float) -> None:
        if math.isfinite(x) and math.isfinite(y):
            self.state.pose_s, self.state.pose_xy = now_s, (x, y)

    def on_broadcast(self, now_s: float) -> None:
        self.state.broadcast_s = now_s

    def on_answer(self, now_s: float) -> None:
        self.state.answer_s = now_s

    def on_estop(self, now_s: float, engaged: bool) -> None:
        """An e-stop message from any source: a heartbeat; if ``engaged``, it latches the stop.
        A release message never clears the latch."""
        self.state.estop_s = now_s
        if engaged:
            self.state.estop_engaged = True
            self.state.estop_stop_s = now_s

    def reset_estop(self, now_s: float) -> tuple[bool, str]:
        """A deliberate reset of the latched e-stop: ``(done, why)``. Refused while a source
        still asserts stop (a stop message within ``estop_timeout_s``)."""
        last_stop = self.state.estop_stop_s
        if last_stop is not None and now_s - last_stop <= self.config.estop_timeout_s:
            return False, f"refused: a stop message arrived {now_s - last_stop:.2f} s ago"
        if self.config.use_estop and (
            self.state.estop_s is None or now_s - self.state.estop_s > self.config.estop_timeout_s
        ):
            return False, "refused: no live e-stop heartbeat"
        was = self.state.estop_engaged
        self.state.estop_engaged = False
        self.state.estop_latched_by_loss = False
        return True, "e-stop reset" if was else "e-stop was not engaged"

    # ---- decision -------------------------------------------------------------------------
    def stop_reasons(self, now_s: float) -> list[str]:
        """Why the robot must stand still now (empty: it may move)."""
        c, s = self.config, self.state
        reasons = []
        for name, stamp in (
            ("mocap pose", s.pose_s),
            ("broadcast", s.broadcast_s),
            ("server answer", s.answer_s),
        ):
            if stamp is None:
                reasons.append(f"no {name} yet")
            elif now_s - stamp > c.stale_after_s:
                reasons.append(f"{name} stale ({now_s - stamp:.2f} s)")
        if c.use_estop:
            if s.estop_s is None:
                reasons.append("no e-stop heartbeat yet")
            elif now_s - s.estop_s > c.estop_timeout_s:
                reasons.append(f"e-stop heartbeat lost ({now_s - s.estop_s:.2f} s)")
                if c.latch_on_heartbeat_loss and not s.estop_engaged:
                    # Judged on every check (the agent's watchdog runs at 10 Hz), so a loss
                    # latches even if nothing else asks in between.
                    s.estop_engaged = True
                    s.estop_latched_by_loss = True
            if s.estop_engaged:
                reasons.append(
                    "e-stop heartbeat was lost (latched until reset)"
                    if s.estop_latched_by_loss
                    else "e-stop engaged (latched until reset)"
                )
        if c.workspace is not None and s.pose_xy is not None:
            x_min, y_min, x_max, y_max = c.workspace
            x, y = s.pose_xy
            if not (x_min <= x <= x_max and y_min <= y <= y_max):
                reasons.append(f"outside the geofence at ({x:.2f}, {y:.2f}) m")
        return reasons

    def filter(self, now_s: float, u: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """The command that may be sent for the policy's ``u``, and the reasons if it is zero."""
        reasons = self.stop_reasons(now_s)
        u = np.asarray(u, dtype=float)
        if reasons or not np.all(np.isfinite(u)):
            return np.zeros(2), reasons or ["non-finite command"]
        return np.clip(u, self.low, self.high), []


class LatchFile:
    """The e-stop latch kept on disk (``engaged`` or ``released``, written atomically), so
    that a restarted agent does not forget a stop: a missing file is released, an unreadable
    one engaged (when in doubt, stop)."""

    def __init__(self, path: str) -> None:
        self.path = path

    def engaged(self) -> bool:
        try:
            with open(self.path) as stream:
                return stream.read().strip() != "released"
        except FileNotFoundError:
            return False
        except OSError:
            return True

    def save(self, engaged: bool) -> None:
        tmp = f"{self.path}.tmp"
        with open(tmp, "w") as stream:
            stream.write("engaged\n" if engaged else "released\n")
        os.replace(tmp, self.path)
