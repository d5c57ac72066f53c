"""What the server reports on ``/diagnostics``, free of ROS: rows the node turns into
``diagnostic_msgs/DiagnosticStatus`` (1 Hz)."""

from __future__ import annotations

from dataclasses import dataclass

from et_core.mocap import REJECTION_REASONS

from et_server.server_logic import ObservationServer


@dataclass(frozen=True)
class Row:
    """One ``DiagnosticStatus``."""

    warn: bool
    name: str
    message: str
    hardware_id: str
    values: list[tuple[str, str]]


class Diagnostics:
    """The counts the server keeps for ``/diagnostics`` beside its logic's own."""

    def __init__(self, robots: int) -> None:
        self.reported_rejections: dict[str, int] = {}
        self.skipped_steps = 0
        """Steps never frozen (real time: the next tick came first)."""
        self.dropped_requests = [0] * robots
        """Rate-limited requests dropped unanswered, per agent service."""

    def rows(self, logic: ObservationServer, robot_names: list[str]) -> list[Row]:
        """Per body: pose samples rejected so far, by reason (WARN while a body's rejections
        grew since the last report); per agent service: requests refused; skipped steps."""
        rows = []
        for body, track in logic.tracks.items():
            counts = {r: logic.rejections.get((body, r), 0) for r in REJECTION_REASONS}
            total = sum(counts.values())
            grew = total > self.reported_rejections.get(body, 0)
            self.reported_rejections[body] = total
            values = [(r, str(c)) for r, c in counts.items()]
            values.append(("track restarts", str(track.reseeds)))
            message = f"{total} pose samples rejected" if total else "poses ok"
            rows.append(Row(grew, f"et_server: mocap {body}", message, body, values))
        for index, name in enumerate(robot_names):
            rejected, limited = logic.rejected_requests[index], logic.rate_limited[index]
            dropped = self.dropped_requests[index]
            rows.append(
                Row(
                    False,
                    f"et_server: requests {name}",
                    f"{rejected} requests rejected, {limited} rate limited, "
                    f"{dropped} of them dropped unanswered",
                    name,
                    [("rejected", str(rejected)), ("rate limited", str(limited)),
                     ("dropped", str(dropped))],
                )
            )  # fmt: skip
        skipped = self.skipped_steps
        rows.append(
            Row(
                bool(skipped),
                "et_server: snapshots",
                f"{skipped} steps skipped",
                "",
                [("skipped steps", str(skipped))],
            )
        )
        return rows
