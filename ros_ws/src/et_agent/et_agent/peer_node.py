"""The peer-to-peer scenario's ROS wiring (issue 30): what an agent node adds to serve its own
robot's fields and to ask its peers for theirs (the logic: :mod:`et_agent.peer_logic`).

An agent node started with ``scenario:=peer_to_peer`` builds one :class:`PeerLink`, which

- subscribes to its robot's and the payload's mocap poses (the server's QoS choice) and to its
  robot's stamped applied input (``/<robot>/<the task's applied topic>``);
- freezes its own fields of step k when the broadcast of step k has come and its samples up to
  t_k are in (polled while a step waits, like the server);
- serves ``et/peer_fields/<robot>`` (``et_interfaces/srv/PeerFields``). A request taken before
  its step is frozen is answered later: the service callback returns a marker, the service's
  ``send_response`` keeps the marker's header instead of sending, and the answer goes out with
  that header once the step is frozen (or a refusal after ``peer_defer_s``). (rclpy's coroutine
  service callbacks would also answer later, but the SingleThreadedExecutor re-runs a pending
  coroutine at every turn of its loop: a busy wait on a 2-core machine.) Every answer is an
  ``et/comm_events`` ``CommEvent`` (agent_mask = the peer alone) and, when accepted, a
  ``CommCost`` on ``et/peer_cost/<robot>`` with the peer's episode ledger;
- asks, for step k, every selected peer j != i at once (``call_async``) and collects the
  answers; its own fields come from its own snapshot (a self-request, ``w_ii = 1``, is charged
  and published as an event without a network hop). To the agent node it is its field client
  (:func:`field_client`): ``call_async`` returns a future that completes with the merged
  :class:`et_agent.agent_logic.Answer` once every answer is in and its own fields are frozen,
  or with what came back (the rest -1) just before the answer budget runs out
  (``BUDGET_MARGIN_S``), so the node's own overdue check does not drop what arrived.
"""

from __future__ import annotations

import math

import numpy as np
from et_core.mocap import yaw_from_quaternion
from et_core.names import COMM_EVENTS, peer_cost_topic, peer_fields_service, request_service
from et_core.tasks import command_spec
from et_interfaces.msg import CommCost, CommEvent, PayloadBroadcast
from et_interfaces.srv import PeerFields, RequestFields
from et_ros.commands import codec
from et_ros.qos import RELIABLE, RELIABLE_PUBLISHED
from geometry_msgs.msg import PoseStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.task import Future

from et_agent.agent_logic import Answer, PendingStep
from et_agent.peer_logic import (
    PAYLOAD,
    ROBOT,
    Deferred,
    OwnSnapshot,
    OwnSnapshotter,
    PeerAnswer,
    PeerCollection,
    PeerServer,
)

BUDGET_MARGIN_S = 0.01
"""The merged answer is handed over this long (at most a tenth of the budget) before the
node's answer budget runs out [s]."""

PEER_REQUEST_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
"""As the server's request QoS: a burst is answered (or refused), not dropped by DDS."""


class Later:
    """What the peer service's callback returns for a request answered later."""

    def __init__(self, token: int) -> None:
        self.token = token


def stamp_seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class PeerLink:
    """Agent ``node.index``'s peer-to-peer side: its own fields served, its peers asked."""

    def __init__(self, node, p, budget_s: float) -> None:
        """``node``: the agent node (``index``, ``config``, ``robot_name``, ``steady``);
        ``p``: its parameters (``et_agent.contract.AgentParameters``); ``budget_s``: its
        answer budget."""
        self.node = node
        self.hand_over_s = budget_s - min(BUDGET_MARGIN_S, budget_s / 10)
        config, self.index = node.config, node.index
        n = config.num_agents
        self.robots = list(p.robot_names)
        if len(self.robots) != n or self.robots[self.index] != node.robot_name:
            raise ValueError(
                f"robot_names {self.robots} must name the team's {n} robots in agent order, "
                f"with {node.robot_name} at {self.index}"
            )
        payload, prefix = p.payload_name, p.mocap_prefix
        self.origin_y_m = p.origin_y_m
        reliability = p.pose_reliability
        policies = {
            "best_effort": ReliabilityPolicy.BEST_EFFORT,
            "reliable": ReliabilityPolicy.RELIABLE,
        }
        if reliability not in policies:
            raise ValueError(
                f"pose_reliability must be one of {list(policies)}, got {reliability!r}"
            )
        self.own = OwnSnapshotter(
            config,
            self.index,
            velocity_window=p.velocity_window,
            stale_after_s=p.stale_pose_after_s,
            timeout_s=p.snapshot_timeout_s,
        )
        self.layout = self.own.layout
        self.server = PeerServer(self.index, n, self.layout, defer_s=p.peer_defer_s or budget_s)
        pose_qos = QoSProfile(
            depth=p.pose_queue_depth,
            reliability=policies[reliability],
            durability=qos_profile_sensor_data.durability,
        )
        for body, name in ((PAYLOAD, payload), (ROBOT, node.robot_name)):
            node.create_subscription(
                PoseStamped,
                f"{prefix}/{name}/pose",
                lambda msg, b=body: self.on_pose(b, msg),
                pose_qos,
            )
        command = command_spec(config)
        self.codec = codec(command.kind)
        node.create_subscription(
            self.codec.stamped,
            f"/{node.robot_name}/{command.applied_topic}",
            self.on_applied,
            RELIABLE,
        )
        self.service = node.create_service(
            PeerFields,
            peer_fields_service(node.robot_name),
            self.on_request,
            qos_profile=PEER_REQUEST_QOS,
        )
        self.service.send_response = self._send_or_keep
        self.headers: dict[int, object] = {}
        """Header of every request answered later, by token."""
        self.clients = {
            j: node.create_client(PeerFields, peer_fields_service(robot))
            for j, robot in enumerate(self.robots)
            if j != self.index
        }
        self.event_pub = node.create_publisher(CommEvent, COMM_EVENTS, RELIABLE_PUBLISHED)
        self.cost_pub = node.create_publisher(
            CommCost, peer_cost_topic(node.robot_name), RELIABLE_PUBLISHED
        )
        self.collection: PeerCollection | None = None
        self.future: Future | None = None
        """The agent node's future for the collection's merged answer."""
        self.deadline_s = 0.0
        self.request_poll = node.create_timer(0.005, self.poll, clock=node.steady, autostart=False)
        self.freeze_poll = node.create_timer(
            0.01, self.try_freeze, clock=node.steady, autostart=False
        )
        node.create_timer(0.05, self.expire, clock=node.steady)

    def now_s(self) -> float:
        return self.node.steady.now().nanoseconds * 1e-9

    # ---- own measurement ------------------------------------------------------------------
    def on_pose(self, body: str, msg: PoseStamped) -> None:
        q = msg.pose.orientation
        error = self.own.on_pose(
            body,
            stamp_seconds(msg.header.stamp),
            msg.pose.position.x,
            msg.pose.position.y - self.origin_y_m,
            yaw_from_quaternion(q.x, q.y, q.z, q.w),
            quaternion_norm=math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w),
        )
        if error:
            # Info, not a warning: a new episode's first samples are rejected (a jump) by the
            # previous episode's track until its first broadcast restarts the tracks from them;
            # the server reports the mocap stream's rejections (/diagnostics, warnings).
            self.node.get_logger().info(error, throttle_duration_sec=1.0)
        elif self.own.pending is not None:
            self.try_freeze()

    def on_applied(self, msg) -> None:
        u = self.codec.decode(msg)
        if not all(math.isfinite(v) for v in u):
            self.node.get_logger().warning(
                f"non-finite applied input {u}", throttle_duration_sec=1.0
            )
            return
        self.own.on_applied(stamp_seconds(msg.header.stamp), u)
        if self.own.pending is not None:
            self.try_freeze()

    def on_broadcast(self, msg: PayloadBroadcast) -> None:
        """Step k's broadcast: its own fields wait to be frozen at the step's stamp."""
        if self.own.arm(msg.episode, msg.step, stamp_seconds(msg.header.stamp), self.now_s()):
            self.freeze_poll.reset()
            self.try_freeze()

    def try_freeze(self) -> None:
        pending = self.own.pending
        snapshot = self.own.try_freeze(self.now_s())
        if snapshot is None:
            if self.own.pending is None:
                self.freeze_poll.cancel()
            return
        self.freeze_poll.cancel()
        if not snapshot.ready:
            self.node.get_logger().warning(
                f"step {pending[1]}: own fields frozen after {self.own.timeout_s:g} s without "
                f"{', '.join(self.own.not_ready()) or 'every sample'}"
            )
        for deferred, answer in self.server.on_frozen(snapshot):
            self.respond_later(deferred, answer)
        self.own_step_frozen(snapshot)

    # ---- serving --------------------------------------------------------------------------
    def _send_or_keep(self, response, header) -> None:
        """The service's ``send_response``: what the executor sends after the callback. A
        :class:`Later` is kept (its header) for :meth:`respond_later`."""
        if isinstance(response, Later):
            self.headers[response.token] = header
        else:
            type(self.service).send_response(self.service, response, header)

    def on_request(self, request: PeerFields.Request, response: PeerFields.Response):
        outcome = self.server.handle(
            int(request.requester),
            int(request.episode),
            int(request.step),
            list(request.field_mask),
            self.now_s(),
        )
        if isinstance(outcome, Deferred):
            return Later(outcome.token)
        return self.fill(
            response,
            int(request.requester),
            list(request.field_mask),
            outcome,
            int(request.episode),
        )

    def respond_later(self, deferred: Deferred, answer: PeerAnswer) -> None:
        header = self.headers.pop(deferred.token, None)
        response = self.fill(
            PeerFields.Response(),
            deferred.requester,
            deferred.field_mask.tolist(),
            answer,
            deferred.episode,
        )
        if header is not None:
            type(self.service).send_response(self.service, response, header)

    def expire(self) -> None:
        for deferred, answer in self.server.expire(self.now_s()):
            self.respond_later(deferred, answer)

    def fill(self, response, requester: int, field_mask, answer: PeerAnswer, episode: int):
        """``response`` from ``answer``; publishes its event (and the ledger if charged)."""
        response.accepted, response.error, response.step = (
            answer.accepted,
            answer.error,
            answer.step,
        )
        sec = int(answer.stamp_s)
        response.stamp.sec, response.stamp.nanosec = sec, round((answer.stamp_s - sec) * 1e9)
        response.values = answer.values.tolist()
        response.received = answer.received.tolist()
        self.publish_event(requester, field_mask, answer, response.stamp, episode)
        if not answer.accepted:
            self.node.get_logger().warning(
                f"peer request of agent {requester} refused: {answer.error}",
                throttle_duration_sec=1.0,
            )
        return response

    def publish_event(self, requester: int, field_mask, answer: PeerAnswer, stamp, episode: int):
        n = self.node.config.num_agents
        event = CommEvent(
            episode=episode,
            step=answer.step,
            requester=requester,
            agent_mask=[j == self.index for j in range(n)],
            field_mask=[bool(z) for z in field_mask],
            fields_returned=answer.fields_returned,
            accepted=answer.accepted,
            error=answer.error,
        )
        event.header.stamp = stamp
        self.event_pub.publish(event)
        if answer.accepted:
            ledger = self.server.ledger
            cost = CommCost(
                episode=ledger.episode,
                step=answer.step,
                step_cost=ledger.step_costs.get(answer.step, 0),
                episode_cost=ledger.episode_cost,
            )
            cost.header.stamp = stamp
            self.cost_pub.publish(cost)

    # ---- requesting -----------------------------------------------------------------------
    def service_is_ready(self) -> bool:
        """As a field client: always (each peer's service is tried within the budget)."""
        return True

    def call_async(self, request) -> Future:
        """As a field client: ask the selected peers for the agent node's pending step (its
        broadcast arms the own fields' freeze); the future completes with an ``Answer``."""
        pending: PendingStep = self.node.cycle.pending
        self.on_broadcast(pending.broadcast)
        future = self.future = Future()
        self.deadline_s = self.now_s() + self.hand_over_s
        self.request_poll.reset()
        self.start(pending)  # may complete the future at once (nothing to ask, own fields in)
        return future

    def poll(self) -> None:
        """Retry peers not available yet; hand over what came back at the deadline."""
        if self.collection is None:
            self.request_poll.cancel()
        elif self.now_s() >= self.deadline_s:
            self.hand_over()
        else:
            self.send()

    def hand_over(self) -> None:
        future, self.future = self.future, None
        self.request_poll.cancel()
        answer = self.take()
        if future is not None:
            future.set_result(answer)

    def start(self, pending: PendingStep) -> None:
        """Ask the selected peers for step ``pending`` (the node's pending step)."""
        self.collection = PeerCollection(
            self.index, pending.episode, pending.step, pending.agent_mask, pending.field_mask
        )
        snap = self.own.snapshot
        if snap is not None and snap.key == (pending.episode, pending.step):
            self.own_step_frozen(snap)
        self.send()

    def send(self) -> None:
        """Send the request to every selected peer not asked yet whose service is ready (the
        node's check timer retries within the budget)."""
        c = self.collection
        if c is None:
            return
        for j in c.targets:
            if j in c.sent or not self.clients[j].service_is_ready():
                continue
            c.sent.add(j)
            request = PeerFields.Request(
                requester=self.index,
                episode=c.episode,
                step=c.step,
                field_mask=c.field_mask.tolist(),
            )
            future = self.clients[j].call_async(request)
            future.add_done_callback(lambda f, peer=j, col=c: self.on_answer(col, peer, f))
        self.maybe_done()

    def own_step_frozen(self, snapshot: OwnSnapshot) -> None:
        c = self.collection
        if c is None or c.own_done or (c.episode, c.step) != snapshot.key:
            return
        self_answer = None
        if c.self_requested:
            self_answer = self.server.serve_self(c.field_mask)
            stamp = PeerFields.Response().stamp
            sec = int(snapshot.stamp_s)
            stamp.sec, stamp.nanosec = sec, round((snapshot.stamp_s - sec) * 1e9)
            self.publish_event(self.index, c.field_mask.tolist(), self_answer, stamp, c.episode)
        c.set_own(snapshot, self_answer)
        self.maybe_done()

    def on_answer(self, collection: PeerCollection, peer: int, future) -> None:
        if collection is not self.collection:
            return  # too late: the step was decided without it
        response = future.result()
        collection.add(
            peer,
            PeerAnswer(
                bool(response.accepted),
                response.error,
                int(response.step),
                stamp_seconds(response.stamp),
                np.asarray(response.values, dtype=float),
                np.asarray(response.received, dtype=bool),
                int(np.sum(response.received)),
            ),
        )
        self.maybe_done()

    def maybe_done(self) -> None:
        c = self.collection
        if c is not None and c.complete():
            self.hand_over()

    def take(self) -> Answer:
        """What the pending step received (missing answers: -1); ends its collection."""
        c, self.collection = self.collection, None
        if c is None:
            n, layout = self.node.config.num_agents, self.layout
            return Answer.none(n, layout.num_dims, layout.num_fields)
        return c.merge(self.node.config.num_agents, self.layout)


def field_client(node, p, budget_s: float):
    """The agent node's field client: the server's request service (client-server), or a
    :class:`PeerLink` (``scenario:=peer_to_peer``), which answers the same calls."""
    if p.scenario == "peer_to_peer":
        return PeerLink(node, p, budget_s)
    return node.create_client(RequestFields, request_service(node.robot_name))
