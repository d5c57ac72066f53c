"""Simulator node: the pushing world, published the way a motion-capture driver publishes it.

Publishes every body's pose as ``geometry_msgs/PoseStamped`` on ``<mocap_prefix>/<body>/pose``
(frame ``world``, best-effort sensor QoS, ``mocap_rate_hz``), ``/clock``, one
``et_interfaces/StepTick`` per control step once that step's poses are out, the inputs the
robots actually applied (``/<robot>/applied_cmd_vel``, ``TwistStamped`` stamped with the step
time) and an ``EpisodeResult`` per episode. Takes commands on ``/<robot>/cmd_vel``
(``geometry_msgs/Twist``) and, in lockstep, the agents' ``/et/agent_steps``.

Modes: ``lockstep`` advances one control period once every live agent has answered the current
step (an agent silent for ``lockstep_timeout_s`` of wall time is declared lost: its robot stops);
``realtime`` runs at ``speed`` times real time on a wall timer and applies the newest command.
"""

from __future__ import annotations

import math

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from et_core.config import load_task_config
from et_core.mocap import quaternion_from_yaw
from et_interfaces.msg import AgentStep, EpisodeResult, StepTick
from et_interfaces.srv import ResetEpisode
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg

from et_sim.sim_logic import PoseCorruptor, PushingSimulation, mocap_stamps

# Deep history: reliable KEEP_LAST drops what a slow reader (the recorder) has not acked.
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def to_time(seconds: float) -> Time:
    sec = math.floor(seconds + 1e-10)
    return Time(sec=int(sec), nanosec=min(round((seconds - sec) * 1e9), 999_999_999))


class SimNode(Node):
    """Pushing world + mocap-style pose publisher."""

    def __init__(self) -> None:
        super().__init__("et_sim")
        p = self.declare_parameter
        task = p("task", "pushing").value
        self.mode = p("mode", "lockstep").value
        if self.mode not in ("lockstep", "realtime"):
            raise ValueError(f"parameter mode must be lockstep or realtime, got {self.mode!r}")
        self.speed = float(p("speed", 1.0).value)
        self.mocap_rate_hz = float(p("mocap_rate_hz", 120.0).value)
        prefix = p("mocap_prefix", "/vrpn_mocap").value
        self.frame_id = p("frame_id", "world").value
        self.lockstep_timeout_s = float(p("lockstep_timeout_s", 2.0).value)
        contact_model = p("contact_model", "spring").value
        failure = p("failure", "config").value  # config | on | off
        self.config = load_task_config(task)
        n = self.config.num_agents
        self.robot_names = list(p("robot_names", [f"robot_{i}" for i in range(n)]).value)
        self.payload_name = p("payload_name", "payload").value
        self.publish_clock = bool(p("publish_clock", True).value)
        best_effort = p("pose_reliability", "best_effort").value == "best_effort"
        self.corruptor = PoseCorruptor(
            float(p("pose_noise_m", 0.0).value),
            float(p("pose_noise_rad", 0.0).value),
            float(p("pose_dropout", 0.0).value),
            int(p("noise_seed", 0).value),
        )
        if len(self.robot_names) != n:
            raise ValueError(f"robot_names has {len(self.robot_names)} names, the task has {n}")
        failure_enabled = {"config": None, "on": True, "off": False}[failure]
        self.sim = PushingSimulation(self.config, contact_model, failure_enabled)

        # Sensor-data QoS as a mocap driver offers it, but a deeper history: in lockstep a
        # control period's 30 samples per body leave in one burst.
        # Reliable poses keep all samples (a slow reader then slows the lockstep down instead
        # of losing data).
        pose_qos = (
            QoSProfile(
                depth=100,
                reliability=qos_profile_sensor_data.reliability,
                durability=qos_profile_sensor_data.durability,
            )
            if best_effort
            else QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        )
        bodies = [self.payload_name, *self.robot_names]
        self.pose_pubs = {
            name: self.create_publisher(PoseStamped, f"{prefix}/{name}/pose", pose_qos)
            for name in bodies
        }
        self.world_names = dict(zip(["payload"] + [f"robot_{i}" for i in range(n)], bodies))
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
        self.tick_pub = self.create_publisher(StepTick, "/et/tick", RELIABLE)
        self.result_pub = self.create_publisher(EpisodeResult, "/et/episode_result", RELIABLE)
        self.applied_pubs = [
            self.create_publisher(TwistStamped, f"/{name}/applied_cmd_vel", RELIABLE)
            for name in self.robot_names
        ]
        self.commands = np.zeros((n, 2))
        self.command_stamp = [None] * n
        for index, name in enumerate(self.robot_names):
            self.create_subscription(
                Twist, f"/{name}/cmd_vel", lambda msg, i=index: self.on_cmd_vel(i, msg), 10
            )
        self.create_subscription(AgentStep, "/et/agent_steps", self.on_agent_step, RELIABLE)
        self.create_service(ResetEpisode, "/et/sim/reset", self.on_reset)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.acks: dict[int, np.ndarray] = {}
        self.waiting_since: float | None = None
        self.last_sent_s = 0.0
        self.resend_after_s = float(p("resend_after_s", 0.25).value)
        self.sim_time = 0.0
        if self.mode == "lockstep":
            self.create_timer(0.05, self.watchdog, clock=self.steady)
        else:
            self.create_timer(
                1.0 / (self.mocap_rate_hz * self.speed), self.realtime_tick, clock=self.steady
            )
        self.get_logger().info(
            f"ready: task {self.config.task}, {self.mode}, mocap {self.mocap_rate_hz:.0f} Hz on "
            f"{prefix}/<body>/pose, robots {self.robot_names}"
        )

    # ---- helpers --------------------------------------------------------------------------
    def steady_s(self) -> float:
        return self.steady.now().nanoseconds * 1e-9

    def publish_poses(self, stamp: float, poses: dict[str, tuple[float, float, float]]) -> None:
        for world_name, (x, y, yaw) in poses.items():
            reported = self.corruptor.apply((x, y, yaw))
            if reported is None:
                continue
            msg = PoseStamped()
            msg.header.stamp = to_time(stamp)
            msg.header.frame_id = self.frame_id
            msg.pose.position.x, msg.pose.position.y = float(reported[0]), float(reported[1])
            qx, qy, qz, qw = quaternion_from_yaw(reported[2])
            msg.pose.orientation.x, msg.pose.orientation.y = qx, qy
            msg.pose.orientation.z, msg.pose.orientation.w = qz, qw
            self.pose_pubs[self.world_names[world_name]].publish(msg)

    def publish_time(self, stamp: float) -> None:
        self.sim_time = stamp
        if self.publish_clock:
            self.clock_pub.publish(ClockMsg(clock=to_time(stamp)))

    def publish_step(self, resend: bool = False) -> None:
        """After control step k's poses: applied inputs, tick (or the episode result)."""
        sim = self.sim
        stamp = sim.step_time(sim.step)
        if resend:
            self.publish_poses(stamp, sim.world.poses())
        applied = sim.world.applied_input
        for index, pub in enumerate(self.applied_pubs):
            msg = TwistStamped()
            msg.header.stamp = to_time(stamp)
            msg.header.frame_id = self.robot_names[index]
            msg.twist.linear.x, msg.twist.angular.z = (
                float(applied[index, 0]),
                float(applied[index, 1]),
            )
            pub.publish(msg)
        tick = StepTick(episode=sim.episode, step=sim.step, done=sim.done)
        tick.header.stamp = to_time(stamp)
        tick.header.frame_id = self.frame_id
        self.tick_pub.publish(tick)
        self.last_sent_s = self.steady_s()
        if resend:
            return
        if sim.done:
            out = sim.outcome()
            result = EpisodeResult(
                episode=out.episode,
                seed=out.seed,
                steps=out.steps,
                success=out.success,
                final_distance_m=out.final_distance_m,
                performance=out.performance,
                lost_agents=out.lost_agents,
            )
            result.header.stamp = to_time(stamp)
            self.result_pub.publish(result)
            self.get_logger().info(
                f"episode {out.episode} done: success {out.success}, "
                f"distance {out.final_distance_m:.3f} m, E {out.performance:.2f}"
            )
        self.acks = {}
        self.waiting_since = self.steady_s()

    # ---- callbacks ------------------------------------------------------------------------
    def on_reset(self, request: ResetEpisode.Request, response: ResetEpisode.Response):
        period = self.sim.period
        start = (math.floor(self.sim_time / period + 1e-9) + 1) * period
        self.sim.reset(int(request.seed), int(request.episode), start)
        self.commands[:] = 0.0
        self.publish_time(start)
        self.publish_poses(start, self.sim.world.poses())
        self.sim.world.applied_input[:] = 0.0
        self.publish_step()
        response.success = True
        response.message = (
            f"episode {request.episode} (seed {request.seed}) starts at t = {start:.2f} s"
        )
        self.get_logger().info(response.message)
        return response

    def on_cmd_vel(self, index: int, msg: Twist) -> None:
        values = (msg.linear.x, msg.angular.z)
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warning(f"ignoring non-finite cmd_vel of {self.robot_names[index]}")
            return
        self.commands[index] = values
        self.command_stamp[index] = self.steady_s()

    def on_agent_step(self, msg: AgentStep) -> None:
        sim = self.sim
        if self.mode != "lockstep" or not sim.active or sim.done:
            return
        if msg.episode != sim.episode or msg.step != sim.step:
            return  # a late answer to an earlier step
        if not 0 <= msg.agent < self.config.num_agents or len(msg.control) != 2:
            self.get_logger().warning(f"ignoring malformed AgentStep from agent {msg.agent}")
            return
        if msg.agent in sim.lost:
            self.get_logger().info(f"agent {msg.agent} is back")
            sim.lost.discard(msg.agent)
        self.acks[msg.agent] = np.asarray(msg.control, dtype=float)
        self.maybe_advance()

    def maybe_advance(self) -> None:
        live = set(range(self.config.num_agents)) - self.sim.lost
        if self.sim.active and not self.sim.done and live <= set(self.acks):
            commands = np.zeros((self.config.num_agents, 2))
            for agent, control in self.acks.items():
                commands[agent] = control
            self.advance_control_period(commands)

    def advance_control_period(self, commands: np.ndarray) -> None:
        sim = self.sim
        completed = False
        while not completed:
            t_before = sim.now_s
            completed = sim.advance_substep(commands)
            for stamp in mocap_stamps(t_before, sim.now_s, self.mocap_rate_hz, sim.start_s):
                self.publish_poses(stamp, sim.poses_at(stamp))
            self.publish_time(sim.now_s)
        self.publish_step()

    def watchdog(self) -> None:
        sim = self.sim
        if not sim.active or sim.done or self.waiting_since is None:
            return
        if self.steady_s() - self.last_sent_s > self.resend_after_s:
            # Re-send this step's poses and tick: a subscriber matched late or a lost message
            # must not stall the episode (the server ignores a step it already froze).
            self.publish_step(resend=True)
        if self.steady_s() - self.waiting_since < self.lockstep_timeout_s:
            return
        missing = set(range(self.config.num_agents)) - sim.lost - set(self.acks)
        if missing:
            self.get_logger().error(
                f"no command from agents {sorted(missing)} for step {sim.step} within "
                f"{self.lockstep_timeout_s} s: their robots stop"
            )
            sim.lost |= missing
        self.maybe_advance()

    def realtime_tick(self) -> None:
        sim = self.sim
        if not sim.active or sim.done:
            return
        target = self.sim_time + 1.0 / self.mocap_rate_hz
        now = self.steady_s()
        stale_after = 0.5 / max(self.speed, 1e-9)
        commands = self.commands.copy()
        for index, stamp in enumerate(self.command_stamp):
            if stamp is None or now - stamp > stale_after:
                commands[index] = 0.0  # no fresh command: the robot's own watchdog stops it
        while sim.now_s < target - 1e-9 and not sim.done:
            if sim.advance_substep(commands):
                self.publish_poses(sim.now_s, sim.poses_at(sim.now_s))
                self.publish_time(sim.now_s)
                self.publish_step()
        if not sim.done:
            self.publish_poses(target, sim.poses_at(target))
            self.publish_time(target)


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = SimNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
