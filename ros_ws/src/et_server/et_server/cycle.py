"""The server's per-step cycle, free of ROS: which step waits to be frozen, whether its data
is in, which broadcast goes out again, and what a skipped step waited for.

The node (``et_server.server_node``) passes the steady-clock time ``now_s`` in; ticks and
broadcasts are its messages (anything with ``.episode``, ``.step`` and ``.header.stamp``).
"""

from __future__ import annotations

from typing import Any

from et_server.contract import ServerParameters
from et_server.diagnostics import Diagnostics
from et_server.server_logic import (
    FreezeTrigger,
    ObservationServer,
    TickKind,
    inputs_ready,
    not_ready,
    resend_due,
)

RESEND_POLL_S = 0.05
"""How often the server looks for a broadcast to re-send (steady clock) [s]."""


def stamp_seconds(stamp: Any) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class FreezeCycle:
    """Step k from its tick to its broadcast, and the broadcast's re-sends."""

    def __init__(
        self,
        logic: ObservationServer,
        params: ServerParameters,
        diagnostics: Diagnostics,
        log: Any,
    ) -> None:
        self.logic, self.diagnostics, self.log = logic, diagnostics, log
        self.timer = params.snapshot_trigger == "timer"
        """Timer trigger: the newest poses are the snapshot (no tick to wait for)."""
        self.trigger = FreezeTrigger(params.snapshot_timeout_s)
        self.resend_after_s = params.resend_after_s
        self.applied_stamp: list[float | None] = [None] * logic.config.num_agents
        """Per robot: the stamp of its newest applied input [s]."""
        self.current: Any = None
        """The newest broadcast sent (None: none in this episode)."""
        self.current_sent_s = 0.0

    def reset(self) -> None:
        self.applied_stamp = [None] * self.logic.config.num_agents
        self.trigger.clear()
        self.current = None

    def on_tick(self, tick: Any, now_s: float) -> Any:
        """A simulator's tick: the broadcast to send again (a re-sent tick of a frozen step),
        True if the tick's step now waits to be frozen, else None."""
        kind = self.trigger.classify(self.logic, tick.episode, tick.step)
        if kind is TickKind.FROZEN:
            # The simulator re-sends a tick while it still waits for a decision: pass the
            # broadcast on again, so that an agent whose decision was lost publishes it again.
            if self.current is not None and self.current.step == tick.step:
                return self.current
        elif kind is TickKind.NEW:
            pending = self.trigger.tick
            if pending is not None:
                self.report_skipped(pending, tick.step, now_s)
            self.trigger.arm(tick, now_s)
            return True
        return None

    def report_skipped(self, pending: Any, next_step: int, now_s: float) -> None:
        """Step ``pending`` was never frozen: the simulator (real time) ticked the next step
        before its poses and inputs were in. Counted, and logged once a second with what it
        waited for, so that a step without a broadcast is never silent."""
        self.diagnostics.skipped_steps += 1
        if self.logic.log_due(("snapshot", "skipped"), now_s):
            stamp_s = stamp_seconds(pending.header.stamp)
            waiting = not_ready(self.logic, self.applied_stamp, stamp_s)
            self.log.warning(
                f"step {pending.step} skipped ({self.diagnostics.skipped_steps} so far): step "
                f"{next_step} began before its {', '.join(waiting) or 'data'} arrived"
            )

    def due(self, now_s: float) -> tuple[Any, bool, float] | None:
        """The pending tick, whether all its data came and how long it waited, once it is to
        be frozen now (the trigger is then cleared); None while it waits."""
        tick = self.trigger.tick
        t = stamp_seconds(tick.header.stamp)
        # Timer trigger: the newest poses are the snapshot (staleness is judged in freeze).
        ready = self.timer or (self.logic.poses_ready(t) and inputs_ready(self.applied_stamp, t))
        if not self.trigger.due(now_s, ready):
            return None
        self.trigger.clear()
        return tick, ready, self.trigger.waited_s(now_s)

    def sent(self, broadcast: Any, now_s: float) -> None:
        self.current, self.current_sent_s = broadcast, now_s

    def resend(self, now_s: float) -> Any:
        """The broadcast to send again now (some agent has not asked for it), or None."""
        msg = self.current
        if msg is None or msg.episode != self.logic.episode:
            return None
        if resend_due(self.logic, msg.step, now_s, self.current_sent_s, self.resend_after_s):
            self.current_sent_s = now_s
            return msg
        return None
