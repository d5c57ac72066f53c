"""The server's field-request service plumbing (rclpy): its QoS, the drain of a queued burst,
dropping a rate-limited request unanswered, and the messages built from a ``FieldAnswer``."""

from __future__ import annotations

import functools
from collections.abc import Callable

from et_core.names import COMM_COST, COMM_EVENTS, request_service
from et_interfaces.msg import CommCost, CommEvent
from et_interfaces.srv import RequestFields
from et_ros.qos import RELIABLE_PUBLISHED
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.qos import QoSProfile, ReliabilityPolicy

from et_server.diagnostics import Diagnostics
from et_server.server_logic import CostLedger, FieldAnswer, ObservationServer

# A deep request queue: a burst on one agent's service is answered (or refused) rather than
# dropped by DDS before the server sees it. The same depth is the answer writer's history: a
# burst of answers (``drain``) must fit in it until the client acknowledges them, or a
# reliable answer lost on the way cannot be repaired.
REQUEST_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
DRAIN_LIMIT = 100
"""Requests served per request callback at most (``drain``), so that the other callbacks
(poses, ticks) still run between bursts."""
DROPPED = RequestFields.Response()
"""What a request callback returns for a request dropped unanswered (``send_unless_dropped``)."""


def send_unless_dropped(service, response, header) -> None:
    """``service.send_response``, except for ``DROPPED``: rclpy's executor sends whatever a
    service callback returns, and a rate-limited request must cost no answer."""
    if response is not DROPPED:
        type(service).send_response(service, response, header)


def drain(service, serve: Callable, limit: int = DRAIN_LIMIT) -> None:
    """Serve (``serve(request, response) -> response``), in this callback, up to ``limit``
    requests queued behind this one on ``service``. rclpy's executor takes one request per
    service per wait-set round (about a millisecond here), so behind a flood an agent's own
    request would wait longer than its answer budget, and the queue would overflow; drained,
    it waits only for the requests ahead of it (tens of microseconds each to refuse).
    Rate-limited ones are dropped unanswered (counted on ``/diagnostics``): answering a flood
    costs the CPU the other agents' answers need."""
    try:
        for _ in range(limit):
            with service.handle:
                request, header = service.handle.service_take_request(RequestFields.Request)
            if header is None:
                return
            service.send_response(serve(request, RequestFields.Response()), header)
    except InvalidHandle:
        return  # the service is being destroyed (shutdown)


def fill(response: RequestFields.Response, answer: FieldAnswer) -> RequestFields.Response:
    response.accepted, response.error, response.step = answer.accepted, answer.error, answer.step
    sec = int(answer.stamp_s)
    response.stamp.sec, response.stamp.nanosec = sec, round((answer.stamp_s - sec) * 1e9)
    response.values = answer.values.tolist()
    response.received = answer.received.tolist()
    response.own_values = answer.own_values.tolist()
    return response


def event_msg(
    episode: int, request: RequestFields.Request, answer: FieldAnswer, stamp
) -> CommEvent:
    event = CommEvent(
        episode=episode,
        step=answer.step,
        requester=int(request.requester),
        agent_mask=list(request.agent_mask),
        field_mask=list(request.field_mask),
        fields_returned=answer.fields_returned,
        accepted=answer.accepted,
        error=answer.error,
    )
    event.header.stamp = stamp
    return event


def cost_msg(episode: int, step: int, ledger: CostLedger, stamp) -> CommCost:
    cost = CommCost(
        episode=episode,
        step=step,
        step_cost=ledger.step_costs.get(step, 0),
        episode_cost=ledger.episode_cost,
    )
    cost.header.stamp = stamp
    return cost


def create_request_services(node, robot_names: list[str], callback: Callable) -> list:
    """One request service per agent, ``callback(request, response, index)``: the requester's
    identity is the endpoint it calls (which SROS2 permissions can restrict to that robot's
    enclave), not a message field."""
    services = [
        node.create_service(
            RequestFields,
            request_service(name),
            lambda request, response, i=index: callback(request, response, i),
            qos_profile=REQUEST_QOS,
        )
        for index, name in enumerate(robot_names)
    ]
    for service in services:
        # rclpy's executor sends whatever the callback returns; a rate-limited request taken
        # by the executor (not by ``drain``) is dropped unanswered too: the answer would cost
        # this process, the rogue and every other client of the service (each reads the
        # service's replies) the CPU the other agents' answers need.
        service.send_response = functools.partial(send_unless_dropped, service)
    return services


class RequestDesk:
    """Serves or refuses the requests of every agent's service, and publishes their events
    (``/et/comm_events``) and the episode's cost (``/et/comm_cost``) on ``node``."""

    def __init__(
        self,
        node,
        logic: ObservationServer,
        diagnostics: Diagnostics,
        on_charge: Callable[[], None],
    ) -> None:
        self.logic, self.diagnostics, self.log = logic, diagnostics, node.get_logger()
        self.cost_pub = node.create_publisher(CommCost, COMM_COST, RELIABLE_PUBLISHED)
        self.event_pub = node.create_publisher(CommEvent, COMM_EVENTS, RELIABLE_PUBLISHED)
        self.on_charge = on_charge
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)

    def steady_s(self) -> float:
        return self.steady.now().nanoseconds * 1e-9

    def serve(
        self, request: RequestFields.Request, response: RequestFields.Response, endpoint: int
    ) -> RequestFields.Response:
        """Serve or refuse one request on ``endpoint``'s service; ``DROPPED`` (counted) if it
        is rate limited (refused beyond the endpoint's budget this step): never answered."""
        logic = self.logic
        answer = logic.handle_request(
            int(request.requester),
            int(request.step),
            list(request.agent_mask),
            list(request.field_mask),
            endpoint=endpoint,
        )
        if not answer.accepted:
            # Counted always, logged once a second per endpoint (a flood cannot flood the log),
            # published as an event only within the endpoint's per-step budget.
            publish_event = logic.count_rejection(endpoint)
            if logic.log_due((f"agent {endpoint}", "request"), self.steady_s()):
                self.log.warning(
                    f"request on agent {endpoint}'s service rejected "
                    f"({logic.rejected_requests[endpoint]} so far): {answer.error}"
                )
            if not publish_event:
                self.diagnostics.dropped_requests[endpoint] += 1
                return DROPPED  # before any of its answer is built
        fill(response, answer)
        self.event_pub.publish(event_msg(logic.episode, request, answer, response.stamp))
        if answer.accepted:
            self.cost_pub.publish(
                cost_msg(logic.episode, answer.step, logic.ledger, response.stamp)
            )
            self.on_charge()
        return response
