"""Observation server node: aggregates mocap poses, broadcasts b, serves field requests.

Subscribes to every body's ``PoseStamped`` (best effort, so reliable publishers match too) and
the robots' applied inputs; on each ``/et/tick`` it waits until every body's pose for that step
has arrived (or ``snapshot_timeout_s`` of wall time has passed), freezes the snapshot, and
publishes ``/et/broadcast``. Service ``/et/request_fields/<robot>`` (one per agent: the
requester is the endpoint) returns exactly the requested
(agent, field) values of the snapshot and charges them to the episode's cost (eq. 10), which is
published on ``/et/comm_cost``; every request is logged on ``/et/comm_events``. Implausible
pose samples are rejected (``et_core.mocap``), counted per body and reason, logged once per
second per body and reason, and published on ``/diagnostics`` (1 Hz).
"""

from __future__ import annotations

import functools
import math
import os

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from et_core.config import load_task_config
from et_core.geometry import goal_problem
from et_core.mocap import POSE_RELIABILITY_CHOICES, REJECTION_REASONS, yaw_from_quaternion
from et_core.names import (
    BROADCAST,
    COMM_COST,
    COMM_EVENTS,
    SERVER_RESET,
    SERVER_SET_GOAL,
    TICK,
    request_service,
)
from et_core.tasks import command_spec
from et_interfaces.msg import CommCost, CommEvent, PayloadBroadcast, StepTick
from et_interfaces.srv import RequestFields, ResetEpisode, SetGoal
from et_ros.commands import codec
from et_ros.main import run_nodes
from et_ros.params import declare
from et_ros.qos import RELIABLE, RELIABLE_PUBLISHED
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from et_server.contract import ServerParameters
from et_server.server_logic import (
    FreezeTrigger,
    ObservationServer,
    ServerState,
    TickKind,
    inputs_ready,
    not_ready,
    resend_due,
)

# A deep request queue: a burst on one agent's service is answered (or refused) rather than
# dropped by DDS before the server sees it. The same depth is the answer writer's history: a
# burst of answers (``drain_requests``) must fit in it until the client acknowledges them, or
# a reliable answer lost on the way cannot be repaired.
REQUEST_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
DRAIN_LIMIT = 100
"""Requests served per request callback at most (``drain_requests``), so that the other
callbacks (poses, ticks) still run between bursts."""
DROPPED = RequestFields.Response()
"""What a request callback returns for a request dropped unanswered (``send_unless_dropped``)."""


def send_unless_dropped(service, response, header) -> None:
    """``service.send_response``, except for ``DROPPED``: rclpy's executor sends whatever a
    service callback returns, and a rate-limited request must cost no answer."""
    if response is not DROPPED:
        type(service).send_response(service, response, header)


POSE_RELIABILITY = dict(
    zip(POSE_RELIABILITY_CHOICES, (ReliabilityPolicy.BEST_EFFORT, ReliabilityPolicy.RELIABLE))
)


def stamp_seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class ServerNode(Node):
    """Client-server scenario of the paper: the server aggregates, agents choose what to get."""

    def __init__(self) -> None:
        super().__init__("et_server")
        self.config = None
        p = declare(self, ServerParameters, derived={"robot_names": self._robot_names})
        n = self.config.num_agents
        self.robot_names, payload = list(p.robot_names), p.payload_name
        command = command_spec(self.config)
        self.codec = codec(command.kind)
        applied_topic = p.applied_input_topic or command.applied_topic
        self.freeze_trigger = FreezeTrigger(p.snapshot_timeout_s)
        # A team's mocap poses are shifted by its origin in a shared world; its policy works in
        # the team frame.
        self.origin_y_m = p.origin_y_m
        self.logic = ObservationServer(
            self.config,
            [payload, *self.robot_names],
            velocity_window=p.velocity_window,
            stale_after_s=p.stale_after_s,
            requests_per_step=p.requests_per_step,
        )
        self.applied_stamp = [None] * n
        # Where the running episode's cost ledger is kept (written at every charge), so that a
        # server restarted mid-episode resumes it instead of starting C from zero ("": off).
        self.state_file = p.state_file
        self.was_reset = False
        bodies = [payload, *self.robot_names]
        pose_topics = list(p.pose_topics)  # per body, payload first; remaps
        if pose_topics == [""]:
            pose_topics = [f"{p.mocap_prefix}/{name}/{p.pose_suffix}" for name in bodies]
        if len(pose_topics) != len(bodies):
            raise ValueError(
                f"pose_topics needs {len(bodies)} topics (payload first), got {len(pose_topics)}"
            )
        # Best effort (reliable publishers match too) with a deep queue: in lockstep a control
        # period's samples (30 at 120 Hz) arrive in one burst, and sensor QoS's depth of 5 would
        # drop some of them at random, so the finite-difference velocity would span a different
        # interval from run to run.
        # best_effort matches any publisher; reliable (only against a reliable publisher, e.g.
        # the simulator with pose_reliability:=reliable) loses no sample, so a lockstep run is
        # the offline episode exactly: a best-effort reader may drop samples under CPU load.
        pose_qos = QoSProfile(
            depth=p.pose_queue_depth,
            reliability=POSE_RELIABILITY[p.pose_reliability],
            durability=qos_profile_sensor_data.durability,
        )
        for name, topic in zip(bodies, pose_topics):
            self.create_subscription(
                PoseStamped, topic, lambda msg, body=name: self.on_pose(body, msg), pose_qos
            )
        # tick: freeze when the simulator says step k is posed (sim, lockstep or real time);
        # timer: freeze every control period on this node's clock (robot mode, real mocap).
        self.trigger = p.snapshot_trigger
        self.applied_stamped = p.applied_input_type == "stamped"
        for index, name in enumerate(self.robot_names):
            self.create_subscription(
                self.codec.stamped if self.applied_stamped else self.codec.message,
                f"/{name}/{applied_topic}",
                lambda msg, i=index: self.on_applied(i, msg),
                RELIABLE if self.applied_stamped else 10,
            )
        self.timer_step: int | None = None
        self.timer_started_s: float | None = None
        if self.trigger == "timer":
            self.create_timer(self.config.timing.control_period_s, self.on_period)
            self.resume_timer_episode()
        self.create_subscription(StepTick, TICK, self.on_tick, RELIABLE)
        self.broadcast_pub = self.create_publisher(PayloadBroadcast, BROADCAST, RELIABLE_PUBLISHED)
        self.cost_pub = self.create_publisher(CommCost, COMM_COST, RELIABLE_PUBLISHED)
        self.event_pub = self.create_publisher(CommEvent, COMM_EVENTS, RELIABLE_PUBLISHED)
        # One request service per agent: the requester's identity is the endpoint it calls
        # (which SROS2 permissions can restrict to that robot's enclave), not a message field.
        self.request_services = [
            self.create_service(
                RequestFields,
                request_service(name),
                lambda request, response, i=index: self.on_request_service(request, response, i),
                qos_profile=REQUEST_QOS,
            )
            for index, name in enumerate(self.robot_names)
        ]
        for service in self.request_services:
            # rclpy's executor sends whatever the callback returns; a rate-limited request
            # taken by the executor (not by ``drain_requests``) is dropped unanswered too: the
            # answer would cost this process, the rogue and every other client of the service
            # (each reads the service's replies) the CPU the other agents' answers need.
            service.send_response = functools.partial(send_unless_dropped, service)
        self.create_service(ResetEpisode, SERVER_RESET, self.on_reset)
        self.create_service(SetGoal, SERVER_SET_GOAL, self.on_set_goal)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        # Polls for the snapshot timeout only while a step waits to be frozen (a pose or an
        # input arriving tries at once): an idle 100 Hz timer costs CPU the agents need.
        self.freeze_poll = self.create_timer(
            0.01, self.try_freeze, clock=self.steady, autostart=False
        )
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.reported_rejections: dict[str, int] = {}
        self.skipped_steps = 0
        """Steps never frozen (real time: the next tick came first); on /diagnostics."""
        self.dropped_requests = [0] * len(self.robot_names)
        """Rate-limited requests dropped unanswered, per agent service; on /diagnostics."""
        self.create_timer(1.0, self.publish_diagnostics, clock=self.steady)
        # Re-send the current broadcast to agents that have not asked for this step yet: a
        # late-matched subscription or a lost message must not cost an agent its step.
        self.resend_after_s = p.resend_after_s
        self.current: PayloadBroadcast | None = None
        self.current_sent_s = 0.0
        self.create_timer(0.05, self.resend, clock=self.steady)
        self.get_logger().info(f"ready: task {self.config.task}, robots {self.robot_names}")

    def _robot_names(self, values: dict) -> list[str]:
        """``robot_names``'s default: ``robot_<i>`` for each agent of the task."""
        self.config = load_task_config(values["task"])
        return [f"robot_{i}" for i in range(self.config.num_agents)]

    def on_period(self) -> None:
        """Timer trigger: freeze the newest poses as control step k of the running episode."""
        if self.timer_step is None:
            return
        if self.timer_step >= self.config.timing.episode_steps:
            self.get_logger().info(f"episode {self.logic.episode} over")
            self.timer_step = None
            return
        tick = StepTick(episode=self.logic.episode, step=self.timer_step)
        tick.header.stamp = self.get_clock().now().to_msg()
        if self.timer_step == 0:
            self.timer_started_s = self.now_s()
            self.save_state()
        self.arm_freeze(tick)
        self.timer_step += 1
        self.try_freeze()

    def save_state(self) -> None:
        """The episode, its ledger, goal and pose history, for a restart (atomically)."""
        if self.state_file:
            ServerState.of(self.logic, self.timer_started_s).save(self.state_file)

    def now_s(self) -> float:
        """The node clock [s] (wall clock in robot mode, where the timer trigger runs)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def saved_state(self) -> ServerState | None:
        """The state file's content, or None when there is none (or it cannot be read, which
        is logged): what a restarted server resumes from."""
        if not self.state_file or not os.path.exists(self.state_file):
            return None
        try:
            return ServerState.load(self.state_file)
        except ValueError as error:
            self.get_logger().error(str(error))
            return None

    def resume(self, state: ServerState, step: int) -> None:
        """Take up ``state``'s episode at ``step`` with its ledger and goal."""
        state.restore(self.logic)
        self.was_reset = True
        self.get_logger().warning(
            f"resumed episode {state.episode} at step {step} with its ledger "
            f"(C = {state.ledger.episode_cost} so far) from {self.state_file}"
        )

    def resume_timer_episode(self) -> None:
        """Timer trigger, at start-up: a server restarted during a running episode takes it
        up at the step the team is at, with its ledger (nothing to do if none runs)."""
        state = self.saved_state()
        if state is None or state.started_s is None:
            return
        step = state.step_at(self.now_s(), self.config.timing.control_period_s)
        if step >= self.config.timing.episode_steps:
            return
        self.resume(state, step)
        self.timer_step, self.timer_started_s = step, state.started_s

    def resume_episode(self, episode: int, step: int) -> bool:
        """A server (re)started mid-episode: take the running episode from the simulator's
        tick, and its ledger from the state file when it holds that episode. False if there
        is nothing to resume (then the tick is not ours)."""
        state = None if self.was_reset else self.saved_state()
        if state is None or state.episode != episode:
            return False
        self.resume(state, step)
        return True

    def on_reset(self, request: ResetEpisode.Request, response: ResetEpisode.Response):
        self.logic.reset(int(request.episode), int(request.seed))
        self.was_reset = True
        if self.trigger == "timer":
            # Keep the robots' last poses: a real mocap stream does not restart with an episode.
            self.timer_step, self.timer_started_s = 0, None
        self.applied_stamp = [None] * self.config.num_agents
        self.freeze_trigger.clear()
        self.current = None
        self.save_state()
        response.success, response.message = True, f"server reset for episode {request.episode}"
        return response

    def on_set_goal(self, request: SetGoal.Request, response: SetGoal.Response):
        goal = (float(request.x_m), float(request.y_m))
        problem = goal_problem(*goal)
        if problem is not None:
            response.success, response.message = False, problem
            self.get_logger().warning(f"set_goal refused: {problem}")
            return response
        self.logic.builder.set_goal(*goal)
        self.save_state()
        response.success, response.message = True, f"goal set to {goal} m"
        return response

    def on_pose(self, body: str, msg: PoseStamped) -> None:
        q = msg.pose.orientation
        # The node clock is the stamps' time base: wall time for a mocap driver, /clock with
        # use_sim_time in a simulated graph (zero until the first /clock: not checked then).
        now_s = self.get_clock().now().nanoseconds * 1e-9 or None
        error = self.logic.on_pose(
            body,
            stamp_seconds(msg.header.stamp),
            msg.pose.position.x,
            msg.pose.position.y - self.origin_y_m,
            yaw_from_quaternion(q.x, q.y, q.z, q.w),
            now_s=now_s,
            quaternion_norm=math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w),
        )
        if error:
            if self.logic.log_due(self.logic.last_rejection, self.steady_s()):
                self.get_logger().warning(error)
        elif self.freeze_trigger.tick is not None:
            self.try_freeze()

    def steady_s(self) -> float:
        return self.steady.now().nanoseconds * 1e-9

    def publish_diagnostics(self) -> None:
        """Per body: pose samples rejected so far, by reason (``/diagnostics``, 1 Hz); WARN
        while a body's rejections grew in the last second."""
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        for body, track in self.logic.tracks.items():
            counts = {r: self.logic.rejections.get((body, r), 0) for r in REJECTION_REASONS}
            total = sum(counts.values())
            grew = total > self.reported_rejections.get(body, 0)
            self.reported_rejections[body] = total
            status = DiagnosticStatus(
                level=DiagnosticStatus.WARN if grew else DiagnosticStatus.OK,
                name=f"et_server: mocap {body}",
                message=f"{total} pose samples rejected" if total else "poses ok",
                hardware_id=body,
            )
            status.values = [KeyValue(key=r, value=str(c)) for r, c in counts.items()]
            status.values.append(KeyValue(key="track restarts", value=str(track.reseeds)))
            array.status.append(status)
        for index, name in enumerate(self.robot_names):
            rejected, limited = self.logic.rejected_requests[index], self.logic.rate_limited[index]
            array.status.append(
                DiagnosticStatus(
                    level=DiagnosticStatus.OK,
                    name=f"et_server: requests {name}",
                    message=f"{rejected} requests rejected, {limited} rate limited, "
                    f"{self.dropped_requests[index]} of them dropped unanswered",
                    hardware_id=name,
                    values=[
                        KeyValue(key="rejected", value=str(rejected)),
                        KeyValue(key="rate limited", value=str(limited)),
                        KeyValue(key="dropped", value=str(self.dropped_requests[index])),
                    ],
                )
            )
        array.status.append(
            DiagnosticStatus(
                level=DiagnosticStatus.WARN if self.skipped_steps else DiagnosticStatus.OK,
                name="et_server: snapshots",
                message=f"{self.skipped_steps} steps skipped",
                values=[KeyValue(key="skipped steps", value=str(self.skipped_steps))],
            )
        )
        self.diagnostics_pub.publish(array)

    def on_applied(self, index: int, msg) -> None:
        error = self.logic.on_applied_input(index, *self.codec.decode(msg))
        if error:
            self.get_logger().warning(error, throttle_duration_sec=1.0)
            return
        now = self.now_s()
        self.applied_stamp[index] = stamp_seconds(msg.header.stamp) if self.applied_stamped else now
        if self.freeze_trigger.tick is not None:
            self.try_freeze()

    def on_tick(self, msg: StepTick) -> None:
        if self.trigger == "timer":
            return  # this server keeps its own clock; a simulator's ticks are not its steps
        if msg.done:
            return
        if not self.was_reset:
            self.resume_episode(msg.episode, msg.step)  # restarted mid-episode: pick it up
        kind = self.freeze_trigger.classify(self.logic, msg.episode, msg.step)
        if kind is TickKind.FROZEN:
            # The simulator re-sends a tick while it still waits for a decision: pass the
            # broadcast on again, so that an agent whose decision was lost publishes it again.
            if self.current is not None and self.current.step == msg.step:
                self.broadcast_pub.publish(self.current)
        elif kind is TickKind.NEW:
            pending = self.freeze_trigger.tick
            if pending is not None:
                self.report_skipped(pending, msg.step)
            self.arm_freeze(msg)
            self.try_freeze()

    def report_skipped(self, pending: StepTick, next_step: int) -> None:
        """Step ``pending`` was never frozen: the simulator (real time) ticked the next step
        before its poses and inputs were in. Counted, and logged once a second with what it
        waited for, so that a step without a broadcast is never silent."""
        self.skipped_steps += 1
        if self.logic.log_due(("snapshot", "skipped"), self.steady_s()):
            waiting = not_ready(self.logic, self.applied_stamp, stamp_seconds(pending.header.stamp))
            self.get_logger().warning(
                f"step {pending.step} skipped ({self.skipped_steps} so far): step {next_step} "
                f"began before its {', '.join(waiting) or 'data'} arrived"
            )

    def arm_freeze(self, tick: StepTick) -> None:
        """Step ``tick`` waits to be frozen: poll for its timeout until it is."""
        self.freeze_trigger.arm(tick, self.steady_s())
        self.freeze_poll.reset()

    def try_freeze(self) -> None:
        trigger = self.freeze_trigger
        tick = trigger.tick
        if tick is None:
            self.freeze_poll.cancel()
            return
        t = stamp_seconds(tick.header.stamp)
        # Timer trigger: the newest poses are the snapshot (staleness is judged in freeze).
        ready = self.trigger == "timer" or (
            self.logic.poses_ready(t) and inputs_ready(self.applied_stamp, t)
        )
        now_s = self.steady_s()
        if not trigger.due(now_s, ready):
            return
        trigger.clear()
        self.freeze_poll.cancel()
        try:
            snapshot = self.logic.freeze(tick.step, t)
        except ValueError as error:
            self.get_logger().error(f"step {tick.step}: cannot freeze a snapshot: {error}")
            return
        if not ready:
            self.get_logger().warning(
                f"step {tick.step}: froze after {trigger.waited_s(now_s):.2f} s without every "
                f"pose/input (stale: {snapshot.stale_bodies})"
            )
        msg = PayloadBroadcast(
            episode=snapshot.episode,
            step=snapshot.step,
            values=snapshot.broadcast.tolist(),
            labels=list(self.logic.builder.broadcast_labels),
        )
        msg.header.stamp = tick.header.stamp
        msg.header.frame_id = "world"
        self.broadcast_pub.publish(msg)
        self.current, self.current_sent_s = msg, self.steady_s()
        self.save_state()  # after the broadcast (its latency counts): the poses just used

    def resend(self) -> None:
        msg, now_s = self.current, self.steady_s()
        if msg is None or msg.episode != self.logic.episode:
            return
        if resend_due(self.logic, msg.step, now_s, self.current_sent_s, self.resend_after_s):
            self.broadcast_pub.publish(msg)
            self.current_sent_s = now_s

    def on_request_service(
        self, request: RequestFields.Request, response: RequestFields.Response, endpoint: int
    ) -> RequestFields.Response:
        answered = self.on_request(request, response, endpoint)
        self.drain_requests(endpoint)
        return answered

    def drain_requests(self, endpoint: int, limit: int = DRAIN_LIMIT) -> None:
        """Serve, in this callback, up to ``limit`` requests queued behind this one on the
        same service. rclpy's executor takes one request per service per wait-set round (about
        a millisecond here), so behind a flood an agent's own request would wait longer than
        its answer budget, and the queue would overflow; drained, it waits only for the
        requests ahead of it (tens of microseconds each to refuse). Rate-limited ones are
        dropped unanswered (counted on ``/diagnostics``): answering a flood costs the CPU the
        other agents' answers need."""
        service = self.request_services[endpoint]
        try:
            for _ in range(limit):
                with service.handle:
                    request, header = service.handle.service_take_request(RequestFields.Request)
                if header is None:
                    return
                service.send_response(
                    self.on_request(request, RequestFields.Response(), endpoint), header
                )
        except InvalidHandle:
            return  # the service is being destroyed (shutdown)

    def on_request(
        self, request: RequestFields.Request, response: RequestFields.Response, endpoint: int
    ) -> RequestFields.Response:
        """Serve or refuse one request on ``endpoint``'s service; ``DROPPED`` (counted) if it
        is rate limited (refused beyond the endpoint's budget this step): never answered."""
        answer = self.logic.handle_request(
            int(request.requester),
            int(request.step),
            list(request.agent_mask),
            list(request.field_mask),
            endpoint=endpoint,
        )
        if not answer.accepted:
            # Counted always, logged once a second per endpoint (a flood cannot flood the log),
            # published as an event only within the endpoint's per-step budget.
            publish_event = self.logic.count_rejection(endpoint)
            if self.logic.log_due((f"agent {endpoint}", "request"), self.steady_s()):
                self.get_logger().warning(
                    f"request on agent {endpoint}'s service rejected "
                    f"({self.logic.rejected_requests[endpoint]} so far): {answer.error}"
                )
            if not publish_event:
                self.dropped_requests[endpoint] += 1
                return DROPPED  # before any of its answer is built
        response.accepted, response.error, response.step = (
            answer.accepted,
            answer.error,
            answer.step,
        )
        sec = int(answer.stamp_s)
        response.stamp.sec, response.stamp.nanosec = sec, round((answer.stamp_s - sec) * 1e9)
        response.values = answer.values.tolist()
        response.received = answer.received.tolist()
        response.own_values = answer.own_values.tolist()
        event = CommEvent(
            episode=self.logic.episode,
            step=answer.step,
            requester=int(request.requester),
            agent_mask=list(request.agent_mask),
            field_mask=list(request.field_mask),
            fields_returned=answer.fields_returned,
            accepted=answer.accepted,
            error=answer.error,
        )
        event.header.stamp = response.stamp
        self.event_pub.publish(event)
        if answer.accepted:
            ledger = self.logic.ledger
            cost = CommCost(
                episode=self.logic.episode,
                step=answer.step,
                step_cost=ledger.step_costs.get(answer.step, 0),
                episode_cost=ledger.episode_cost,
            )
            cost.header.stamp = response.stamp
            self.cost_pub.publish(cost)
            self.save_state()
        return response


def main(args: list[str] | None = None) -> None:
    # EventsExecutor: the server takes every pose sample of the mocap stream and every request
    # of a flood; in C++ each costs a third of the CPU (scripts/bench_executors.py).
    run_nodes("et_server", lambda: [ServerNode()], args, executor="events")


if __name__ == "__main__":
    main()
