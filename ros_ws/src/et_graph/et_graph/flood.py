"""A rogue request flood on one agent's service, and what the real agents missed under it.

Used by the load test (``tests/graph/test_graph_e2e.py``) and ``scripts/bench_flood.py``. The
flood is bounded in count and rate and goes to loopback only (the graph's own DDS domain).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from et_core.names import AGENT_STEPS, in_namespace


class RequestFlood:
    """Bad field requests sent to ``service`` at ``rate_hz``, at most ``count`` of them.

    Each request names a step that never exists (``step``), so the server must reject it; every
    future is kept, so the caller can check that each one was answered (none dropped
    silently). The rogue's reply queue is deep: what is measured is the server, not the rogue
    dropping its own replies. The rate is kept on average: each timer callback sends every
    request due by then (a loaded Python process fires its timer late, and one request per
    callback reached only 290-460 of 500 requests/s on 2 cores).
    """

    def __init__(
        self, node, service: str, rate_hz: float, count: int, requester: int = 0, step: int = 10**6
    ) -> None:
        from et_interfaces.srv import RequestFields
        from rclpy.clock import Clock, ClockType
        from rclpy.qos import QoSProfile

        self.node, self.rate_hz, self.count = node, rate_hz, count
        self.client = node.create_client(
            RequestFields, service, qos_profile=QoSProfile(depth=min(max(count, 10), 5000))
        )
        self.request = RequestFields.Request(
            requester=requester, step=step, agent_mask=[True] * 3, field_mask=[True] * 6
        )
        self.sent: list = []
        self.answered: list = []
        self.timer = None
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.started_s = 0.0
        self.last_sent_s = 0.0

    def start(self) -> None:
        """Start sending (a no-op once started)."""
        if self.timer is None:
            self.started_s = self._now_s()
            self.timer = self.node.create_timer(1.0 / self.rate_hz, self._send, clock=self.steady)

    def stop(self) -> None:
        if self.timer is not None:
            self.node.destroy_timer(self.timer)
            self.timer = None

    @property
    def done(self) -> bool:
        """Every request sent and answered."""
        return len(self.sent) >= self.count and len(self.answered) >= len(self.sent)

    def _now_s(self) -> float:
        return self.steady.now().nanoseconds * 1e-9

    def _send(self) -> None:
        due = min(self.count, int((self._now_s() - self.started_s) * self.rate_hz) + 1)
        if len(self.sent) >= due:
            return
        while len(self.sent) < due:
            future = self.client.call_async(self.request)
            future.add_done_callback(lambda f: self.answered.append(f.result()))
            self.sent.append(future)
        self.last_sent_s = self._now_s()

    @property
    def sending_s(self) -> float:
        """Seconds from the start to the last request sent (the achieved rate's time base)."""
        return max(self.last_sent_s - self.started_s, 0.0)


@dataclass
class AgentMisses:
    """One agent's requests over a recording: a request is a step where it asked for fields."""

    requests: int = 0
    missed_requests: int = 0
    fields: int = 0
    missed_fields: int = 0
    missed_steps: list[tuple[int, int]] = field(default_factory=list)
    """(episode, step) of every request with a missed field."""


def requested_fields(record: str | Path, namespace: str = "") -> Iterator[tuple[Any, int]]:
    """Each recorded AgentStep message, in log order, with the number of fields it requested:
    the fields requested at step k are the previous step's decision (``[c > 0] x [d > 0]``,
    eqs. 2-3); what of them was missed is the message's ``missed_fields``."""
    from mcap_ros2.reader import read_ros2_messages

    previous: dict[tuple[int, int], tuple[int, int]] = {}
    topics = [in_namespace(namespace, AGENT_STEPS)]
    for message in read_ros2_messages(str(record), topics=topics):
        msg = message.ros_msg
        asked = previous.get((msg.episode, msg.agent))
        previous[(msg.episode, msg.agent)] = (
            sum(c > 0 for c in msg.comm_agents),
            sum(d > 0 for d in msg.comm_fields),
        )
        # Step 0 asks by the reset decision, which is not recorded: it counts if it missed.
        yield msg, asked[0] * asked[1] if asked is not None else msg.missed_fields


def missed_answers(record: str | Path, num_agents: int, namespace: str = "") -> list[AgentMisses]:
    """Per agent, the requested fields that did not arrive within the answer budget, read back
    from a recording's AgentStep messages (:func:`requested_fields`)."""
    misses = [AgentMisses() for _ in range(num_agents)]
    for msg, requested in requested_fields(record, namespace):
        if requested == 0:
            continue
        agent = misses[msg.agent]
        agent.requests += 1
        agent.fields += requested
        agent.missed_fields += msg.missed_fields
        if msg.missed_fields:
            agent.missed_requests += 1
            agent.missed_steps.append((msg.episode, msg.step))
    return misses


def main(argv: list[str] | None = None) -> int:
    """A rogue client in its own process (``python -m et_graph.flood --service S``): floods
    for ``--seconds``, waits up to 2 s for the last answers, prints one line of counts."""
    import argparse
    import json
    import time

    import rclpy
    from rclpy.executors import ExternalShutdownException

    parser = argparse.ArgumentParser(description=main.__doc__.splitlines()[0])
    parser.add_argument("--service", required=True)
    parser.add_argument("--rate-hz", type=float, default=500.0)
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node("rogue_client")
    flood = RequestFlood(node, args.service, args.rate_hz, int(args.rate_hz * args.seconds))
    started = time.monotonic()
    try:
        while not flood.client.wait_for_service(timeout_sec=0.5):
            pass
        started = time.monotonic()
        flood.start()
        while time.monotonic() - started < args.seconds + 2.0 and not flood.done:
            rclpy.spin_once(node, timeout_sec=0.01)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        flood.stop()
        print(json.dumps({"sent": len(flood.sent), "answered": len(flood.answered),
                          "sending_s": round(flood.sending_s, 2),
                          "seconds": round(time.monotonic() - started, 2)}), flush=True)  # fmt: skip
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
