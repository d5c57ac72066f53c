"""Robot mode: run a trained policy on real robots under a motion-capture system (no simulator).

    python scripts/run_robots.py --rig docs/rig.example.yaml

Starts the observation server (snapshots on its own clock every control period, from the mocap
poses), one agent per robot with the safety layer (clamp, watchdog, e-stop, geofence, zero on
exit), and the recorder. Before anything moves it runs a pre-flight check: every body must be
seen at the expected rate with finite poses, and the policy must match the task and team size;
otherwise it refuses to start and says what is wrong. Discovery stays on loopback unless the rig
file says ``discovery: subnet`` (the one explicit way to widen it). The rig file is
``et_graph.rig``; ``scripts/run_robots.py`` is the command line (``main``).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from et_core.config import load_task_config
from et_core.names import AGENT_STEPS, BROADCAST, absolute, agent_node_name

from et_graph.graph import Graph, GraphOptions, executable
from et_graph.rig import RigConfig, RobotSpec, load_rig

__all__ = [
    "RigConfig",
    "RobotRun",
    "RobotSpec",
    "launch_nodes",
    "load_rig",
    "main",
    "preflight",
    "reset_estop",
    "start",
    "wait_agents",
]


def preflight(
    graph: Graph, rig: RigConfig, seconds: float = 2.0, discovery_s: float = 5.0
) -> list[str]:
    """Problems that forbid starting (empty: go). Each pose topic's rate is measured over
    ``seconds`` once every topic has delivered a first pose (or ``discovery_s`` has passed):
    DDS discovery of a new subscription takes a second or more on a loaded machine, and those
    seconds are not the mocap's rate."""
    from et_core.policy import PolicyError, load_policy
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import QoSProfile, qos_profile_sensor_data

    problems = []
    config = load_task_config(rig.task)
    if len(rig.robots) != config.num_agents:
        problems.append(
            f"the rig has {len(rig.robots)} robots, the task '{config.task}' "
            f"needs {config.num_agents}"
        )
    else:
        try:
            load_policy(rig.policy, config)
        except PolicyError as error:
            problems.append(f"policy: {error}")
    topics = [rig.payload_pose_topic, *(r.pose_topic for r in rig.robots)]
    counts = dict.fromkeys(topics, 0)
    bad = dict.fromkeys(topics, 0)

    def count(topic, msg) -> None:
        p = msg.pose.position
        if math.isfinite(p.x) and math.isfinite(p.y):
            counts[topic] += 1
        else:
            bad[topic] += 1

    # Best effort (matches any mocap publisher) with a deep queue: a burst of samples (the
    # simulated rig publishes each dynamics step's samples once it is integrated) must be
    # counted, not dropped by sensor QoS's depth of 5.
    counting_qos = QoSProfile(
        depth=1000,
        reliability=qos_profile_sensor_data.reliability,
        durability=qos_profile_sensor_data.durability,
    )
    subs = [
        graph.node.create_subscription(PoseStamped, t, lambda m, t=t: count(t, m), counting_qos)
        for t in topics
    ]
    deadline = time.monotonic() + discovery_s
    while not all(counts[t] or bad[t] for t in topics) and time.monotonic() < deadline:
        graph.spin_for(0.05)
    counts.update(dict.fromkeys(topics, 0))  # the rate counts from here
    graph.spin_for(seconds)
    for sub in subs:
        graph.node.destroy_subscription(sub)
    expected = 0.8 * rig.mocap_rate_hz * seconds
    for topic in topics:
        if counts[topic] < expected:
            problems.append(
                f"{topic}: {counts[topic] / seconds:.0f} Hz of finite poses, "
                f"expected >= {0.8 * rig.mocap_rate_hz:.0f} Hz"
            )
        if bad[topic]:
            problems.append(f"{topic}: {bad[topic]} non-finite poses")
    return problems


@dataclass
class RobotRun:
    """One robot-mode run: the orchestrator's graph (no simulator) and its rig."""

    graph: Graph
    rig: RigConfig
    final_payload: tuple[float, float] | None = None
    commands: dict[str, list] = field(default_factory=dict)
    reset_clients: dict[str, object] = field(default_factory=dict)
    """Robot name -> its agent's e-stop reset client (made once: a client made again for each
    call can miss its first answers while DDS matches it)."""
    restarts: list[str] = field(default_factory=list)
    """Every node restarted during the run, with its exit code and when."""

    def state_file(self, name: str) -> str:
        """Where a node keeps what its restart needs (the server's ledger and step, an
        agent's e-stop latch): in the run's log directory."""
        return str(Path(self.graph.options.log_dir).resolve() / name)


def start(rig: RigConfig, log_dir: Path, record: str | None) -> RobotRun:
    """The orchestrator's own node in the rig's domain (discovery widened only for
    ``discovery: subnet``); no node process is started yet."""
    options = GraphOptions(
        task=rig.task,
        policy=rig.policy,
        record=record,
        log_dir=str(log_dir),
        domain_id=rig.domain_id,
    )
    graph = Graph(options)
    if rig.discovery == "subnet":
        graph.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    config = load_task_config(rig.task)
    graph.config, graph.num_agents = config, config.num_agents
    graph.init_ros()
    return RobotRun(graph=graph, rig=rig)


def launch_nodes(run: RobotRun) -> None:
    """Start the server (snapshots on its timer), the recorder (if recording) and one agent per
    robot with the safety layer. A previous run's state files are not this run's: a new run is
    a deliberate start (a stop still asserted reaches the agents on the latched e-stop)."""
    rig, graph = run.rig, run.graph
    Path(graph.options.log_dir).mkdir(parents=True, exist_ok=True)
    for name in ["server.state.json", *(f"{r.name}.estop" for r in rig.robots)]:
        Path(run.state_file(name)).unlink(missing_ok=True)
    policy = str(Path(rig.policy).resolve())
    names = [r.name for r in rig.robots]
    common = ["--ros-args", "-p", f"task:={rig.task}"]
    graph.start_process(
        "server",
        [
            executable("et_server", "server_node"),
            *common,
            "-p",
            "snapshot_trigger:=timer",
            "-p",
            "applied_input_type:=plain",
            "-p",
            "applied_input_topic:=cmd_vel",
            "-p",
            f"robot_names:=[{','.join(names)}]",
            "-p",
            f"pose_topics:=[{','.join([rig.payload_pose_topic, *(r.pose_topic for r in rig.robots)])}]",
            "-p",
            f"stale_after_s:={rig.watchdog_s}",
            "-p",
            f"state_file:={run.state_file('server.state.json')}",
        ],
    )
    if graph.options.record:
        graph.start_process(
            "recorder",
            [
                executable("et_server", "recorder_node"),
                "--ros-args",
                "-p",
                f"output:={Path(graph.options.record).resolve()}",
            ],
        )
    workspace = ",".join(str(v) for v in rig.workspace)
    for index, robot in enumerate(rig.robots):
        graph.start_process(
            f"agent_{index}",
            [
                executable("et_agent", "agent_node"),
                *common,
                "-p",
                f"agent_index:={index}",
                "-p",
                f"robot_name:={robot.name}",
                "-p",
                f"policy:={policy}",
                "-p",
                "safety:=true",
                "-p",
                f"mocap_pose_topic:={robot.pose_topic}",
                "-p",
                f"cmd_topic:={robot.cmd_topic + ('_preview' if rig.dry_run else '')}",
                "-p",
                f"cmd_type:={robot.cmd_type}",
                "-p",
                f"dry_run:={str(rig.dry_run).lower()}",
                "-p",
                f"workspace:=[{workspace}]",
                "-p",
                f"max_speed_mps:={rig.max_speed_mps}",
                "-p",
                f"max_turn_rate_radps:={rig.max_turn_rate_radps}",
                "-p",
                f"watchdog_s:={rig.watchdog_s}",
                "-p",
                f"estop_topic:={rig.estop_topic}",
                "-p",
                f"estop_timeout_s:={rig.estop_timeout_s}",
                "-p",
                f"latch_file:={run.state_file(f'{robot.name}.estop')}",
                "-r",
                f"__node:={agent_node_name(robot.name)}",
            ],
        )


def reset_estop(run: RobotRun, timeout_s: float = 5.0) -> dict[str, tuple[bool, str]]:
    """Deliberately reset every agent's latched e-stop (``/<agent node>/reset_estop``,
    std_srvs/Trigger): robot name -> (done, message). Each agent refuses while a stop message
    arrived within its e-stop timeout."""
    from std_srvs.srv import Trigger

    results = {}
    for robot in run.rig.robots:
        client = run.reset_clients.get(robot.name)
        if client is None:
            service = f"/{agent_node_name(robot.name)}/reset_estop"
            client = run.reset_clients[robot.name] = run.graph.node.create_client(Trigger, service)
        deadline = time.monotonic() + timeout_s
        while not client.service_is_ready() and time.monotonic() < deadline:
            run.graph.spin_for(0.05)
        if not client.service_is_ready():
            results[robot.name] = (False, "reset service not available")
            continue
        answer = run.graph.call(client, Trigger.Request(), timeout_s=timeout_s)
        results[robot.name] = (bool(answer.success), answer.message)
    return results


def drive(run: RobotRun, seconds: float) -> None:
    """Spin for ``seconds`` of the running episode, restarting a crashed server or agent
    (``GraphOptions.max_restarts`` each; a restarted server takes up the step and ledger from
    its state file, a restarted agent its e-stop latch). Raises RuntimeError when a node dies
    once too often: the caller stops the team."""
    graph = run.graph
    start_s = time.monotonic()
    while (elapsed := time.monotonic() - start_s) < seconds:
        graph.restart_dead(run.restarts, f"{elapsed:.1f} s into the episode")
        graph.spin_for(min(0.1, seconds - elapsed))


def wait_agents(run: RobotRun, timeout_s: float = 60.0) -> None:
    """Wait until the server's reset service and every agent are connected; raises
    ``RuntimeError`` if a node exited, ``TimeoutError`` after ``timeout_s``."""
    graph = run.graph
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if graph.failed_processes():
            raise RuntimeError(f"nodes exited during start-up: {graph.failed_processes()}")
        if (
            graph.server_reset.service_is_ready()
            and graph.node.count_publishers(absolute(AGENT_STEPS)) >= graph.num_agents
            and graph.node.count_subscribers(absolute(BROADCAST)) >= graph.num_agents
        ):
            graph.spin_for(1.0)
            return
        graph.spin_for(0.1)
    raise TimeoutError("robot-mode nodes not ready")


def main(argv: list[str] | None = None, *, root: Path | None = None) -> int:
    """The robot-mode command line: pre-flight, then one episode's worth of control on the rig.
    ``root`` is the repository (default: the current directory; ``--out`` defaults to
    ``<root>/runs/robot``). 0: done; 1: a node exited with an error; 3: pre-flight failed."""
    root = Path.cwd() if root is None else root
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rig", required=True)
    parser.add_argument("--out", default=str(root / "runs" / "robot"))
    parser.add_argument(
        "--software-estop",
        action="store_true",
        help="publish the e-stop heartbeat (released) from this console",
    )
    args = parser.parse_args(argv)
    rig = load_rig(args.rig)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run = start(rig, out / "logs", str(out / "run.mcap"))
    graph = run.graph
    problems = preflight(graph, rig)
    if problems:
        print("run_robots: pre-flight failed, not starting:", file=sys.stderr)
        for problem in problems:
            print(f"  - {problem}", file=sys.stderr)
        graph.stop()
        return 3
    print("run_robots: pre-flight ok")
    estop = None
    if args.software_estop:
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Bool

        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        estop = graph.node.create_publisher(Bool, rig.estop_topic, latched)
        graph.node.create_timer(0.1, lambda: estop.publish(Bool(data=False)))
    from rclpy.executors import ExternalShutdownException

    # SIGTERM ends the run as Ctrl-C does: every node stopped, final zero commands sent.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    interrupted, failure = False, ""
    try:
        launch_nodes(run)
        wait_agents(run)
        from et_interfaces.srv import ResetEpisode

        graph.call(graph.server_reset, ResetEpisode.Request(seed=0, episode=0))
        config = graph.config
        drive(run, config.timing.control_period_s * (config.timing.episode_steps + 2))
    except (KeyboardInterrupt, ExternalShutdownException):
        interrupted = True
    except RuntimeError as error:
        failure = str(error)
    finally:
        codes = graph.stop()  # SIGINT to every node: each sends its robot a zero command
    for note in run.restarts:
        print(f"run_robots: {note}")
    if interrupted:
        print(f"run_robots: interrupted; robots stopped; exit codes {codes}")
    elif failure:
        print(f"run_robots: stopped the team: {failure}", file=sys.stderr)
        return 1
    else:
        print(f"run_robots: done; exit codes {codes}")
    return 1 if any(code not in (0, None) for code in codes.values()) else 0
