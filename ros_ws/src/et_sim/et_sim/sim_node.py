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

from et_core.config import load_task_config
from et_core.geometry import goal_problem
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
from rosgraph_msgs.msg import Clock as ClockMsg

from et_sim.contract import FAILURES, SimParameters
from et_sim.messages import pose_msg, pose_qos, result_msg, to_time
from et_sim.sim_logic import PoseCorruptor, Simulation
from et_sim.stepping import LOCKSTEP_POLL_S, Stepper, Team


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
        self.corruptor = PoseCorruptor(
            p.pose_noise_m, p.pose_noise_rad, p.pose_dropout, p.noise_seed
        )
        if len(robot_names) != n:
            raise ValueError(f"robot_names has {len(robot_names)} names, the task has {n}")
        failure_enabled = FAILURES[p.failure]
        contact_model = p.contact_model
        qos = pose_qos(p.pose_reliability == "best_effort")
        self.teams: list[Team] = []
        for t in range(num_teams):
            sim = Simulation(self.config, contact_model, failure_enabled)
            team = Team.of(t, num_teams, payload_name, robot_names, spacing, sim)
            bodies = [team.payload_name, *team.robot_names]
            world_keys = body_names(n)
            team.pose_pubs = {
                key: self.create_publisher(PoseStamped, f"{prefix}/{name}/pose", qos)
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
        self.stamp_offset_s = 0.0
        self.stepper = Stepper(self.teams, self, self.get_logger(), p, self.steady_s)
        if self.mode == "lockstep":
            self.create_timer(
                LOCKSTEP_POLL_S, lambda: self.stepper.watchdog(self.steady_s()), clock=self.steady
            )
        else:
            self.create_timer(
                1.0 / (self.mocap_rate_hz * self.speed),
                self.stepper.realtime_tick,
                clock=self.steady,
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

    # ---- StepOutput (et_sim.stepping) -----------------------------------------------------
    def poses(self, stamp: float, poses: dict[str, tuple[float, float, float]], team: Team) -> None:
        for world_name, (x, y, yaw) in poses.items():
            reported = self.corruptor.apply((x, y + team.origin_y_m, yaw))
            if reported is None:
                continue
            team.pose_pubs[world_name].publish(pose_msg(self.stamp(stamp), self.frame_id, reported))

    def clock(self, stamp: float) -> None:
        if self.publish_clock:
            self.clock_pub.publish(ClockMsg(clock=self.stamp(stamp)))

    def team_step(self, team: Team, resend: bool) -> None:
        sim = team.sim
        stamp = sim.step_time(sim.step)
        if resend:
            self.poses(stamp, sim.world.poses(), team)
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
        if not resend and sim.done:
            out = sim.outcome()
            team.result_pub.publish(result_msg(out, self.stamp(stamp), team.namespace or "/"))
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
        start = self.stepper.next_start_s()
        if not self.publish_clock:
            self.stamp_offset_s = self.get_clock().now().nanoseconds * 1e-9 - start
        self.stepper.begin(int(request.seed), int(request.episode), start, self.steady_s())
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
        team.hold.set(index, self.stepper.arrival_s(self.steady_s()), values)

    def on_agent_step(self, team: Team, msg: AgentStep) -> None:
        if self.mode != "lockstep":
            return
        self.stepper.on_agent_step(
            team, msg.episode, msg.step, msg.agent, msg.control, self.steady_s()
        )


def main(args: list[str] | None = None) -> None:
    run_nodes("et_sim", lambda: [SimNode()], args)


if __name__ == "__main__":
    main()
