"""Simulator node: a task's world, published the way a motion-capture driver publishes it.

Publishes every body's pose as ``geometry_msgs/PoseStamped`` on ``<mocap_prefix>/<body>/pose``
(frame ``world``, best-effort sensor QoS, ``mocap_rate_hz``), ``/clock``, one
``et_interfaces/StepTick`` per control step once that step's poses are out, the inputs the
robots actually applied (``/<robot>/<applied_topic>``, the task's command kind stamped with the
step time: pushing ``TwistStamped`` on ``applied_cmd_vel``, transport ``WrenchStamped`` on
``applied_wrench``) and an ``EpisodeResult`` per episode. Takes commands on
``/<robot>/<topic>`` (pushing ``geometry_msgs/Twist`` on ``cmd_vel``, transport ``Wrench`` on
``cmd_wrench``: :func:`et_core.tasks.command_spec`) and, in lockstep, the agents'
``/et/agent_steps``. The world is the task's (:func:`et_core.tasks.make_world`).

Modes: ``lockstep`` advances one control period once every live agent has answered the current
step (an agent silent for ``lockstep_timeout_s`` of wall time is declared lost: its robot stops);
``realtime`` runs at ``speed`` times real time on a wall timer and applies the newest command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from builtin_interfaces.msg import Time
from et_core.config import load_task_config
from et_core.geometry import goal_problem
from et_core.mocap import quaternion_from_yaw
from et_core.names import (
    AGENT_STEPS,
    BROADCAST,
    EPISODE_RESULT,
    SIM_RESET,
    SIM_SET_GOAL,
    TICK,
    absolute,
    in_namespace,
)
from et_core.tasks import command_spec
from et_core.tasks.graph import body_names
from et_interfaces.msg import AgentStep, EpisodeResult, PayloadBroadcast, StepTick
from et_interfaces.srv import ResetEpisode, SetGoal
from et_ros.commands import codec
from et_ros.main import run_nodes
from et_ros.params import declare
from et_ros.qos import RELIABLE, RELIABLE_PUBLISHED
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg

from et_sim.contract import FAILURES, SimParameters
from et_sim.sim_logic import (
    AckOutcome,
    CommandHold,
    LockstepBarrier,
    PoseCorruptor,
    Simulation,
    mocap_stamps,
)


def to_time(seconds: float) -> Time:
    sec = math.floor(seconds + 1e-10)
    return Time(sec=int(sec), nanosec=min(round((seconds - sec) * 1e9), 999_999_999))


@dataclass
class Team:
    """One payload and its robots, simulated in their own frame; mocap poses are published
    shifted by ``origin_y_m`` so that several teams share one world without touching."""

    index: int
    namespace: str
    payload_name: str
    robot_names: list[str]
    origin_y_m: float
    sim: Simulation
    pose_pubs: dict = field(default_factory=dict)
    applied_pubs: list = field(default_factory=list)
    tick_pub: object = None
    result_pub: object = None
    hold: CommandHold | None = None
    """Real time: the robots' commands as they arrived (simulation seconds)."""
    barrier: LockstepBarrier | None = None
    broadcast: tuple[int, int] | None = None
    """``(episode, step)`` of the newest broadcast its server sent."""

    def __post_init__(self) -> None:
        self.barrier = LockstepBarrier(self.sim)


class SimNode(Node):
    """Pushing world(s) + mocap-style pose publisher."""

    def __init__(self) -> None:
        super().__init__("et_sim")
        self.config = None
        p = declare(self, SimParameters, derived={"robot_names": self._robot_names})
        self.mode, self.speed, self.mocap_rate_hz = p.mode, p.speed, p.mocap_rate_hz
        self.frame_id, self.publish_clock = p.frame_id, p.publish_clock
        self.lockstep_timeout_s = p.lockstep_timeout_s
        prefix, num_teams, spacing = p.mocap_prefix, p.teams, p.team_spacing_m
        n = self.config.num_agents
        command = command_spec(self.config)
        self.codec = codec(command.kind)
        robot_names, payload_name = list(p.robot_names), p.payload_name
        best_effort = p.pose_reliability == "best_effort"
        self.corruptor = PoseCorruptor(
            p.pose_noise_m, p.pose_noise_rad, p.pose_dropout, p.noise_seed
        )
        if len(robot_names) != n:
            raise ValueError(f"robot_names has {len(robot_names)} names, the task has {n}")
        failure_enabled = FAILURES[p.failure]
        contact_model = p.contact_model

        # Sensor-data QoS as a mocap driver offers it, but a deeper history: in lockstep a
        # control period's samples leave in one burst. Reliable poses keep all samples (a slow
        # reader then slows the lockstep down instead of losing data).
        pose_qos = (
            QoSProfile(
                depth=100,
                reliability=qos_profile_sensor_data.reliability,
                durability=qos_profile_sensor_data.durability,
            )
            if best_effort
            else QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        )
        self.teams: list[Team] = []
        for t in range(num_teams):
            single = num_teams == 1
            team = Team(
                index=t,
                namespace="" if single else f"/team_{t}",
                payload_name=payload_name if single else f"payload_{t}",
                robot_names=robot_names if single else [f"robot_{n * t + i}" for i in range(n)],
                origin_y_m=t * spacing,
                sim=Simulation(self.config, contact_model, failure_enabled),
            )
            bodies = [team.payload_name, *team.robot_names]
            world_keys = body_names(n)
            team.pose_pubs = {
                key: self.create_publisher(PoseStamped, f"{prefix}/{name}/pose", pose_qos)
                for key, name in zip(world_keys, bodies)
            }
            team.tick_pub = self.create_publisher(
                StepTick, in_namespace(team.namespace, TICK), RELIABLE_PUBLISHED
            )
            team.result_pub = self.create_publisher(
                EpisodeResult, in_namespace(team.namespace, EPISODE_RESULT), RELIABLE_PUBLISHED
            )
            team.applied_pubs = [
                self.create_publisher(
                    self.codec.stamped, f"/{name}/{command.applied_topic}", RELIABLE_PUBLISHED
                )
                for name in team.robot_names
            ]
            # A robot's own watchdog stops it 0.5 s (simulation time) after its last command.
            team.hold = CommandHold(n, stale_after_s=0.5)
            for index, name in enumerate(team.robot_names):
                self.create_subscription(
                    self.codec.message,
                    f"/{name}/{command.topic}",
                    lambda msg, tm=team, i=index: self.on_cmd_vel(tm, i, msg),
                    10,
                )
            self.create_subscription(
                AgentStep,
                in_namespace(team.namespace, AGENT_STEPS),
                lambda msg, tm=team: self.on_agent_step(tm, msg),
                RELIABLE,
            )
            # Whether the server has broadcast the step: agents cannot be late for a step
            # their server never sent (a restarting server must not cost the team its robots).
            self.create_subscription(
                PayloadBroadcast,
                in_namespace(team.namespace, BROADCAST),
                lambda msg, tm=team: setattr(tm, "broadcast", (msg.episode, msg.step)),
                RELIABLE,
            )
            self.teams.append(team)
        self.sim = self.teams[0].sim  # the clock of every team
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
        self.create_service(ResetEpisode, absolute(SIM_RESET), self.on_reset)
        self.create_service(SetGoal, absolute(SIM_SET_GOAL), self.on_set_goal)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.waiting_since: float | None = None
        self.last_sent_s = 0.0
        self.resend_after_s = p.resend_after_s
        self.sim_time = 0.0
        self.sim_time_steady_s = self.steady_s()
        """Steady-clock time [s] at which ``sim_time`` was reached (real time: arrivals)."""
        self.streamed_s = -math.inf
        """Newest stamp published on the pose streams and /clock: both stay in stamp order."""
        self.stamp_offset_s = 0.0
        if self.mode == "lockstep":
            self.create_timer(0.05, self.watchdog, clock=self.steady)
        else:
            self.create_timer(
                1.0 / (self.mocap_rate_hz * self.speed), self.realtime_tick, clock=self.steady
            )
        self.get_logger().info(
            f"ready: task {self.config.task}, {self.mode}, mocap {self.mocap_rate_hz:.0f} Hz on "
            f"{prefix}/<body>/pose, {num_teams} team(s): "
            + "; ".join(f"{tm.payload_name} + {tm.robot_names}" for tm in self.teams)
        )

    def _robot_names(self, values: dict) -> list[str]:
        """``robot_names``'s default: ``robot_<i>`` for each agent of the task."""
        self.config = load_task_config(values["task"])
        return [f"robot_{i}" for i in range(self.config.num_agents)]

    # ---- helpers --------------------------------------------------------------------------
    def stamp(self, sim_s: float):
        """Header stamp of simulation time ``sim_s``: sim time with ``/clock``; without it,
        the wall (system) time, as a motion-capture driver stamps its poses."""
        return to_time(sim_s + self.stamp_offset_s)

    def steady_s(self) -> float:
        return self.steady.now().nanoseconds * 1e-9

    def publish_poses(
        self, stamp: float, poses: dict[str, tuple[float, float, float]], team: Team
    ) -> None:
        for world_name, (x, y, yaw) in poses.items():
            reported = self.corruptor.apply((x, y + team.origin_y_m, yaw))
            if reported is None:
                continue
            msg = PoseStamped()
            msg.header.stamp = self.stamp(stamp)
            msg.header.frame_id = self.frame_id
            msg.pose.position.x, msg.pose.position.y = float(reported[0]), float(reported[1])
            qx, qy, qz, qw = quaternion_from_yaw(reported[2])
            msg.pose.orientation.x, msg.pose.orientation.y = qx, qy
            msg.pose.orientation.z, msg.pose.orientation.w = qz, qw
            team.pose_pubs[world_name].publish(msg)

    def publish_time(self, stamp: float) -> None:
        self.sim_time, self.sim_time_steady_s = stamp, self.steady_s()
        if self.publish_clock and stamp >= self.streamed_s:
            self.clock_pub.publish(ClockMsg(clock=self.stamp(stamp)))

    def stream_until(self, stamp: float) -> None:
        """Real time: publish every team's poses at the mocap-grid samples after the newest
        one streamed, up to ``stamp``, and at ``stamp`` itself, never going back in time (the
        server rejects an older sample)."""
        if stamp <= self.streamed_s:
            return
        sim = self.sim
        since = max(self.streamed_s, stamp - sim.period)
        grid = mocap_stamps(since, stamp, self.mocap_rate_hz, sim.start_s)
        for t in [*(g for g in grid if g < stamp - 1e-9), stamp]:
            for team in self.teams:
                self.publish_poses(t, team.sim.poses_at(t), team)
        self.streamed_s = stamp

    def publish_step(self, resend: bool = False) -> None:
        """After control step k's poses: applied inputs, tick (or the episode result)."""
        for team in self.teams:
            self._publish_team_step(team, resend)
        self.last_sent_s = self.steady_s()
        if not resend:
            self.waiting_since = self.steady_s()

    def _publish_team_step(self, team: Team, resend: bool) -> None:
        sim = team.sim
        stamp = sim.step_time(sim.step)
        if resend:
            self.publish_poses(stamp, sim.world.poses(), team)
        applied = sim.world.applied_input
        for index, pub in enumerate(team.applied_pubs):
            msg = self.codec.encode(applied[index], stamped=True)
            msg.header.stamp = self.stamp(stamp)
            msg.header.frame_id = team.robot_names[index]
            pub.publish(msg)
        tick = StepTick(episode=sim.episode, step=sim.step, done=sim.done)
        tick.header.stamp = self.stamp(stamp)
        tick.header.frame_id = self.frame_id
        team.tick_pub.publish(tick)
        if resend:
            return
        team.barrier.clear()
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
            result.header.stamp = self.stamp(stamp)
            result.header.frame_id = team.namespace or "/"
            team.result_pub.publish(result)
            self.get_logger().info(
                f"{team.namespace or 'team'} episode {out.episode} done: success {out.success}, "
                f"distance {out.final_distance_m:.3f} m, E {out.performance:.2f}"
            )

    # ---- callbacks ------------------------------------------------------------------------
    def on_reset(self, request: ResetEpisode.Request, response: ResetEpisode.Response):
        if self.sim.is_running(int(request.episode), int(request.seed)):
            # A repeated request (its first answer lost in DDS service discovery, the caller
            # asked again): restarting would replay step 0 to agents that have decided it.
            response.success = True
            response.message = (
                f"episode {request.episode} (seed {request.seed}) is already running; "
                "a new episode index restarts it"
            )
            return response
        period = self.sim.period
        start = (math.floor(self.sim_time / period + 1e-9) + 1) * period
        if not self.publish_clock:
            self.stamp_offset_s = self.get_clock().now().nanoseconds * 1e-9 - start
        for team in self.teams:
            # Team t plays seed + t, so that teams differ and team 0 is the single-team episode.
            team.sim.reset(int(request.seed) + team.index, int(request.episode), start)
            team.hold.clear()
            team.sim.world.applied_input[:] = 0.0
        self.publish_time(start)
        for team in self.teams:
            self.publish_poses(start, team.sim.world.poses(), team)
        self.streamed_s = start
        self.publish_step()
        response.success = True
        response.message = (
            f"episode {request.episode} (seed {request.seed}) starts at t = {start:.2f} s"
        )
        self.get_logger().info(response.message)
        return response

    def on_set_goal(self, request: SetGoal.Request, response: SetGoal.Response):
        goal = (float(request.x_m), float(request.y_m))
        problem = goal_problem(*goal)
        if problem is not None:
            response.success, response.message = False, problem
            self.get_logger().warning(f"set_goal refused: {problem}")
            return response
        for team in self.teams:
            team.sim.set_goal(goal)  # in the team's frame
        response.success, response.message = True, f"goal set to {goal} m"
        self.get_logger().info(response.message)
        return response

    def on_cmd_vel(self, team: Team, index: int, msg) -> None:
        values = self.codec.decode(msg)
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warning(f"ignoring non-finite command of {team.robot_names[index]}")
            return
        # Its arrival on the simulation clock: the last /clock time plus the wall time since.
        arrived_s = self.sim_time + (self.steady_s() - self.sim_time_steady_s) * self.speed
        team.hold.set(index, arrived_s, values)

    def on_agent_step(self, team: Team, msg: AgentStep) -> None:
        sim = team.sim
        if self.mode != "lockstep" or not sim.active or sim.done:
            return
        outcome = team.barrier.accept(msg.episode, msg.step, msg.agent, msg.control)
        if outcome is AckOutcome.LATE:
            return  # a late answer to an earlier step
        if outcome is AckOutcome.MALFORMED:
            self.get_logger().warning(f"ignoring malformed AgentStep from agent {msg.agent}")
            return
        if outcome is AckOutcome.BACK:
            self.get_logger().info(f"{team.namespace} agent {msg.agent} is back")
        self.maybe_advance()

    def maybe_advance(self) -> None:
        if not self.sim.active or self.sim.done:
            return
        if all(team.barrier.complete() for team in self.teams):
            self.advance_control_period()

    def advance_control_period(self) -> None:
        commands = [team.barrier.commands() for team in self.teams]
        completed = False
        while not completed:
            t_before = self.sim.now_s
            for team, u in zip(self.teams, commands):
                completed = team.sim.advance_substep(u)
            for stamp in mocap_stamps(
                t_before, self.sim.now_s, self.mocap_rate_hz, self.sim.start_s
            ):
                for team in self.teams:
                    self.publish_poses(stamp, team.sim.poses_at(stamp), team)
            self.publish_time(self.sim.now_s)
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
        for team in self.teams:
            if team.broadcast != (team.sim.episode, team.sim.step):
                self.get_logger().warning(
                    f"{team.namespace or 'team'} step {sim.step}: no broadcast from its server "
                    f"for {self.steady_s() - self.waiting_since:.1f} s; waiting",
                    throttle_duration_sec=5.0,
                )
                continue
            missing = team.barrier.declare_lost()
            if missing:
                self.get_logger().error(
                    f"{team.namespace} no command from agents {sorted(missing)} for step "
                    f"{sim.step} within {self.lockstep_timeout_s} s: their robots stop"
                )
        self.maybe_advance()

    def realtime_tick(self) -> None:
        # In real time the world keeps running after the episode's T steps (as a real one
        # does); the episode result is published once, at step T. A dynamics step is
        # integrated once the clock has passed its end, with the commands as they arrived
        # during it (CommandHold), and its poses go out then.
        sim = self.sim
        if not sim.active:
            return
        target = self.sim_time + 1.0 / self.mocap_rate_hz
        while sim.now_s + sim.dt <= target + 1e-9:
            t0 = sim.now_s
            completed = False
            for team in self.teams:
                completed = team.sim.advance_substep(team.hold.mean(t0, t0 + sim.dt))
            # The server freezes step k once it has poses stamped t_k: they go out now, with
            # the grid samples of the dynamics step before them.
            self.stream_until(sim.now_s)
            self.publish_time(sim.now_s)
            if completed and sim.step <= sim.steps_per_episode:
                self.publish_step()
        self.publish_time(target)


def main(args: list[str] | None = None) -> None:
    run_nodes("et_sim", lambda: [SimNode()], args)


if __name__ == "__main__":
    main()
