"""A stand-in rig: robot mode without hardware (tests, the robot-mode benchmark).

The simulator node plays the motion-capture driver and the robots: real time, vrpn-style pose
topics (``/vrpn_mocap/<body>/pose``, best-effort sensor QoS, wall-clock stamps, no ``/clock``),
``geometry_msgs/Twist`` commands on ``/robot_<i>/cmd_vel``. Robot mode (``et_graph.robots``)
then runs against it exactly as against a real rig, and a console here publishes the e-stop
heartbeat and watches the commands and the payload. The world the stand-in simulates
(``sim_task``) may differ from the task the policy runs (the rig's ``task``): with
``pushing-dr`` the failing robot, its failure time and the physics are drawn from the
episode's seed, while the goal stays the operator's, as on a real rig.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

from et_core.config import load_task_config
from et_core.names import SIM_RESET, absolute

from et_graph.domains import fresh_domain_id
from et_graph.graph import executable
from et_graph.rig import RigConfig, RobotSpec
from et_graph.robots import launch_nodes, preflight, start, wait_agents

MOCAP_PREFIX = "/vrpn_mocap"
"""The pose topics' prefix (the sim node's ``mocap_prefix`` default)."""


def standin_rig_config(policy: str | Path, task: str = "pushing", **changes) -> RigConfig:
    """The rig file of the stand-in: its topics, the task's robots, a domain of 100-200 clear of
    shared-memory leftovers (``et_graph.domains``)."""
    robots = tuple(
        RobotSpec(f"robot_{i}", f"{MOCAP_PREFIX}/robot_{i}/pose", f"/robot_{i}/cmd_vel")
        for i in range(load_task_config(task).num_agents)
    )
    rig = RigConfig(
        task=task,
        policy=str(policy),
        payload_pose_topic=f"{MOCAP_PREFIX}/payload/pose",
        robots=robots,
        domain_id=fresh_domain_id(seed=os.getpid()),
    )
    return replace(rig, **changes)


class StandInRig:
    """A robot-mode run against the stand-in rig, with a console that publishes the e-stop
    heartbeat and records robot 1's commands and the payload's last pose."""

    def __init__(
        self,
        out_dir: Path,
        seed: int,
        failure: str = "disabled",
        sim_task: str | None = None,
        **changes,
    ) -> None:
        """``seed``: the stand-in's episode; ``failure``: the sim node's (``config``: the
        simulated task's actuator failure, ``disabled``: none); ``changes``: RigConfig fields
        (``policy`` required unless given here)."""
        self.rig = standin_rig_config(changes.pop("policy", ""), **changes)
        self.sim_task = sim_task or self.rig.task
        self.run = start(self.rig, out_dir / "logs", str(out_dir / "run.mcap"))
        self.graph = self.run.graph
        try:
            self._start_rig(seed, failure)
        except BaseException:
            self.graph.stop()  # no node or ROS context left behind for the next run
            raise

    def _start_rig(self, seed: int, failure: str) -> None:
        from et_interfaces.srv import ResetEpisode
        from geometry_msgs.msg import PoseStamped, Twist
        from rclpy.qos import (
            DurabilityPolicy,
            QoSProfile,
            ReliabilityPolicy,
            qos_profile_sensor_data,
        )
        from std_msgs.msg import Bool

        g = self.graph
        g.start_process(
            "rig",
            [executable("et_sim", "sim_node"), "--ros-args", "-p", f"task:={self.sim_task}",
             "-p", "mode:=realtime", "-p", "publish_clock:=false", "-p", f"failure:={failure}",
             "-p", f"mocap_rate_hz:={self.rig.mocap_rate_hz}"],
        )  # fmt: skip
        self.commands: list[tuple[float, float]] = []
        """(when robot 1's agent sent it [s, monotonic], its u_v [m/s])."""
        self.payload: tuple[float, float] | None = None
        g.node.create_subscription(Twist, self.rig.robots[1].cmd_topic, self.on_command, 10)
        g.node.create_subscription(
            PoseStamped,
            self.rig.payload_pose_topic,
            lambda m: setattr(self, "payload", (m.pose.position.x, m.pose.position.y)),
            qos_profile_sensor_data,
        )
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.estop_pub = g.node.create_publisher(Bool, self.rig.estop_topic, latched)
        self.estop_engaged = False
        self.heartbeat = True
        g.node.create_timer(0.1, self._heartbeat)
        client = g.node.create_client(ResetEpisode, absolute(SIM_RESET))
        deadline = time.monotonic() + 30
        while not client.service_is_ready() and time.monotonic() < deadline:
            g.spin_for(0.1)
        self.seed, self.sim_reset = seed, client
        g.call(client, ResetEpisode.Request(seed=seed, episode=0))  # place the objects

    def _heartbeat(self) -> None:
        from std_msgs.msg import Bool

        if self.heartbeat:
            self.estop_pub.publish(Bool(data=self.estop_engaged))

    def go(self) -> None:
        """Start robot mode's nodes and the episode."""
        from et_interfaces.srv import ResetEpisode

        launch_nodes(self.run)
        wait_agents(self.run)
        # Restart the rig's episode (a new index: the same one would be taken for a repeated
        # request) as the robot-mode episode starts, so that a failure (when enabled) comes
        # at its time into it, as in training.
        self.graph.call(self.sim_reset, ResetEpisode.Request(seed=self.seed, episode=1))
        self.graph.call(self.graph.server_reset, ResetEpisode.Request(seed=0, episode=0))

    def on_command(self, msg, info) -> None:
        # Stamped with the DDS source time (when the agent sent it, system clock) moved onto
        # the monotonic scale: on a busy machine this process may take a command late, and a
        # command sent before a stop must not count as one sent after it.
        age_s = (time.time_ns() - info["source_timestamp"]) * 1e-9
        self.commands.append((time.monotonic() - age_s, msg.linear.x))

    def commands_since(self, t: float) -> list[float]:
        """Robot 1's commanded u_v [m/s] sent since monotonic time ``t``."""
        return [u for stamp, u in self.commands if stamp >= t]

    def distance_to_goal_m(self) -> float:
        """The payload's last mocap position's distance to the task's goal [m] (inf: none)."""
        if self.payload is None:
            return math.inf
        goal = self.graph.config.episode.goal_m
        return math.hypot(goal[0] - self.payload[0], goal[1] - self.payload[1])


@dataclass
class StandInEpisode:
    """One robot-mode episode on the stand-in rig."""

    seed: int
    final_distance_m: float
    success: bool
    exit_codes: dict[str, int]
    preflight: list[str]
    """Pre-flight problems (the episode is not run when there are any)."""


def run_standin_episode(
    out_dir: Path, policy: str | Path, task: str, seed: int, sim_task: str | None = None
) -> StandInEpisode:
    """Pre-flight, one full episode of robot mode (T steps in real time) and a clean stop,
    on a fresh stand-in rig: a new graph per episode, as a new run on robots."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rig = StandInRig(out_dir, seed, failure="config", sim_task=sim_task, policy=policy, task=task)
    config = rig.graph.config
    distance, problems = math.inf, []
    try:
        problems = preflight(rig.graph, rig.rig)
        if not problems:
            rig.go()
            rig.graph.spin_for(config.timing.control_period_s * config.timing.episode_steps + 1.0)
            distance = rig.distance_to_goal_m()
    finally:
        codes = rig.graph.stop()
    return StandInEpisode(seed, distance, distance <= config.success_radius_m, codes, problems)
