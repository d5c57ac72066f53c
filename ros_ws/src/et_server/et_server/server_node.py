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

from diagnostic_msgs.msg import DiagnosticArray
from et_core.config import load_task_config
from et_core.geometry import goal_problem
from et_core.names import (
    BROADCAST,
    SERVER_RESET,
    SERVER_SET_GOAL,
    TICK,
)
from et_core.tasks import command_spec
from et_interfaces.msg import PayloadBroadcast, StepTick
from et_interfaces.srv import RequestFields, ResetEpisode, SetGoal
from et_ros.commands import codec
from et_ros.main import run_nodes
from et_ros.params import declare
from et_ros.qos import RELIABLE, RELIABLE_PUBLISHED
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from et_server.broadcaster import field_services
from et_server.contract import ServerParameters
from et_server.cycle import RESEND_POLL_S, FreezeCycle, stamp_seconds
from et_server.diagnostics import Diagnostics
from et_server.episodes import EpisodeKeeper
from et_server.messages import broadcast_msg, diagnostic_array, pose_qos, pose_sample
from et_server.requests import RequestDesk, drain
from et_server.server_logic import ObservationServer


class ServerNode(Node):
    """Client-server scenario of the paper: the server aggregates, agents choose what to get."""

    def __init__(self) -> None:
        super().__init__("et_server")
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.config = None
        p = declare(self, ServerParameters, derived={"robot_names": self._robot_names})
        self.robot_names, payload = list(p.robot_names), p.payload_name
        command = command_spec(self.config)
        self.codec = codec(command.kind)
        applied_topic = p.applied_input_topic or command.applied_topic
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
        # tick: freeze when the simulator says step k is posed (sim, lockstep or real time);
        # timer: freeze every control period on this node's clock (robot mode, real mocap).
        self.trigger = p.snapshot_trigger
        log = self.get_logger()
        self.episodes = EpisodeKeeper(self.logic, self.config, p.state_file, log)
        self.diagnostics = Diagnostics(len(self.robot_names))
        self.cycle = FreezeCycle(self.logic, p, self.diagnostics, log)
        bodies = [payload, *self.robot_names]
        pose_topics = list(p.pose_topics)  # per body, payload first; remaps
        if pose_topics == [""]:
            pose_topics = [f"{p.mocap_prefix}/{name}/{p.pose_suffix}" for name in bodies]
        if len(pose_topics) != len(bodies):
            raise ValueError(
                f"pose_topics needs {len(bodies)} topics (payload first), got {len(pose_topics)}"
            )
        qos = pose_qos(p.pose_queue_depth, p.pose_reliability)
        for name, topic in zip(bodies, pose_topics):
            self.create_subscription(
                PoseStamped, topic, lambda msg, body=name: self.on_pose(body, msg), qos
            )
        self.applied_stamped = p.applied_input_type == "stamped"
        for index, name in enumerate(self.robot_names):
            self.create_subscription(
                self.codec.stamped if self.applied_stamped else self.codec.message,
                f"/{name}/{applied_topic}",
                lambda msg, i=index: self.on_applied(i, msg),
                RELIABLE if self.applied_stamped else 10,
            )
        if self.trigger == "timer":
            self.create_timer(self.config.timing.control_period_s, self.on_period)
            self.episodes.resume_timer_episode(self.now_s())
        self.create_subscription(StepTick, TICK, self.on_tick, RELIABLE)
        self.broadcast_pub = self.create_publisher(PayloadBroadcast, BROADCAST, RELIABLE_PUBLISHED)
        self.desk = RequestDesk(self, self.logic, self.diagnostics, self.episodes.save)
        self.request_services = field_services(self, p.serve_fields, self.on_request_service)
        self.create_service(ResetEpisode, SERVER_RESET, self.on_reset)
        self.create_service(SetGoal, SERVER_SET_GOAL, self.on_set_goal)
        # Polls for the snapshot timeout only while a step waits to be frozen (a pose or an
        # input arriving tries at once): an idle 100 Hz timer costs CPU the agents need.
        self.freeze_poll = self.create_timer(
            0.01, self.try_freeze, clock=self.steady, autostart=False
        )
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_timer(1.0, self.publish_diagnostics, clock=self.steady)
        # Re-send the current broadcast to agents that have not asked for this step yet: a
        # late-matched subscription or a lost message must not cost an agent its step.
        self.create_timer(RESEND_POLL_S, self.resend, clock=self.steady)
        self.get_logger().info(f"ready: task {self.config.task}, robots {self.robot_names}")

    def _robot_names(self, values: dict) -> list[str]:
        """``robot_names``'s default: ``robot_<i>`` for each agent of the task."""
        self.config = load_task_config(values["task"])
        return [f"robot_{i}" for i in range(self.config.num_agents)]

    def on_period(self) -> None:
        """Timer trigger: freeze the newest poses as control step k of the running episode."""
        step = self.episodes.next_timer_step(self.now_s())
        if step is None:
            return
        tick = StepTick(episode=self.logic.episode, step=step)
        tick.header.stamp = self.get_clock().now().to_msg()
        self.cycle.trigger.arm(tick, self.steady_s())
        self.freeze_poll.reset()
        self.try_freeze()

    def now_s(self) -> float:
        """The node clock [s] (wall clock in robot mode, where the timer trigger runs)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def on_reset(self, request: ResetEpisode.Request, response: ResetEpisode.Response):
        self.episodes.reset(int(request.episode), int(request.seed), self.trigger == "timer")
        self.cycle.reset()
        self.episodes.save()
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
        self.episodes.save()
        response.success, response.message = True, f"goal set to {goal} m"
        return response

    def on_pose(self, body: str, msg: PoseStamped) -> None:
        stamp_s, x, y, yaw, norm = pose_sample(msg, self.origin_y_m)
        # The node clock is the stamps' time base: wall time for a mocap driver, /clock with
        # use_sim_time in a simulated graph (zero until the first /clock: not checked then).
        now_s = self.get_clock().now().nanoseconds * 1e-9 or None
        error = self.logic.on_pose(body, stamp_s, x, y, yaw, now_s=now_s, quaternion_norm=norm)
        if error:
            if self.logic.log_due(self.logic.last_rejection, self.steady_s()):
                self.get_logger().warning(error)
        elif self.cycle.trigger.tick is not None:
            self.try_freeze()

    def steady_s(self) -> float:
        return self.steady.now().nanoseconds * 1e-9

    def publish_diagnostics(self) -> None:
        """``Diagnostics.rows`` on ``/diagnostics`` (1 Hz)."""
        rows = self.diagnostics.rows(self.logic, self.robot_names)
        self.diagnostics_pub.publish(diagnostic_array(rows, self.get_clock().now().to_msg()))

    def on_applied(self, index: int, msg) -> None:
        error = self.logic.on_applied_input(index, *self.codec.decode(msg))
        if error:
            self.get_logger().warning(error, throttle_duration_sec=1.0)
            return
        now = self.now_s()
        stamp_s = stamp_seconds(msg.header.stamp) if self.applied_stamped else now
        self.cycle.applied_stamp[index] = stamp_s
        if self.cycle.trigger.tick is not None:
            self.try_freeze()

    def on_tick(self, msg: StepTick) -> None:
        if self.trigger == "timer":
            return  # this server keeps its own clock; a simulator's ticks are not its steps
        if msg.done:
            return
        if not self.episodes.was_reset:  # restarted mid-episode: pick it up
            self.episodes.resume_episode(msg.episode, msg.step)
        outcome = self.cycle.on_tick(msg, self.steady_s())
        if outcome is True:
            self.freeze_poll.reset()
            self.try_freeze()
        elif outcome is not None:
            self.broadcast_pub.publish(outcome)

    def try_freeze(self) -> None:
        if self.cycle.trigger.tick is None:
            self.freeze_poll.cancel()
            return
        due = self.cycle.due(self.steady_s())
        if due is None:
            return
        tick, ready, waited_s = due
        self.freeze_poll.cancel()
        try:
            snapshot = self.logic.freeze(tick.step, stamp_seconds(tick.header.stamp))
        except ValueError as error:
            self.get_logger().error(f"step {tick.step}: cannot freeze a snapshot: {error}")
            return
        if not ready:
            self.get_logger().warning(
                f"step {tick.step}: froze after {waited_s:.2f} s without every "
                f"pose/input (stale: {snapshot.stale_bodies})"
            )
        labels = list(self.logic.builder.broadcast_labels)
        msg = broadcast_msg(snapshot, labels, tick.header.stamp)
        self.broadcast_pub.publish(msg)
        self.cycle.sent(msg, self.steady_s())
        self.episodes.save()  # after the broadcast (its latency counts): the poses just used

    def resend(self) -> None:
        msg = self.cycle.resend(self.steady_s())
        if msg is not None:
            self.broadcast_pub.publish(msg)

    def on_request_service(
        self, request: RequestFields.Request, response: RequestFields.Response, endpoint: int
    ) -> RequestFields.Response:
        serve = self.desk.serve
        answered = serve(request, response, endpoint)
        drain(self.request_services[endpoint], lambda req, resp: serve(req, resp, endpoint))
        return answered


def main(args: list[str] | None = None) -> None:
    # EventsExecutor: the server takes every pose sample of the mocap stream and every request
    # of a flood; in C++ each costs a third of the CPU (scripts/bench_executors.py).
    run_nodes("et_server", lambda: [ServerNode()], args, executor="events")


if __name__ == "__main__":
    main()
