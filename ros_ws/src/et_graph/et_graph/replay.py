"""Replay a recorded MCAP into the graph and compare the policy's decisions with the recorded ones.

    python scripts/replay.py runs/demo/run.mcap --policy policies/pushing-event --speed 4

Plays the recorded mocap poses (``/vrpn_mocap/*``), the robots' applied inputs and, when the
recording has them, the simulator's step ticks, at their original timing divided by ``--speed``
into a fresh server and dry-run agents (their commands go to ``*_preview`` topics, never to a
robot). Recordings without ticks (a real rig) are snapshot on the server's own timer instead.
Each agent's decision for every (episode, step) is compared with the recorded ``/et/agent_steps``:
the command the policy would have sent vs the one it sent (``replay`` -> ``Comparison``;
``scripts/replay.py`` is the command line, ``main``).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from et_core.names import AGENT_STEPS, BROADCAST, TICK, absolute
from et_server.recorder_node import message_class
from mcap.reader import make_reader

from et_graph.graph import REQUEST_BUDGET_S, Graph, GraphOptions, executable

REPLAYED = ("/vrpn_mocap/", absolute(TICK))


@dataclass
class Comparison:
    """The replayed decisions and snapshots against the recorded ones."""

    steps_compared: int
    max_abs_difference: float
    """Largest |u_replayed - u_recorded| over all agents, steps and both inputs."""
    median_abs_difference: float
    missing: int
    """Recorded decisions the replay did not reproduce (no decision for that step)."""
    identical_fraction: float
    """Share of compared decisions within 1e-6 of the recorded command (a field answer that
    missed its time budget in one run but not the other changes a decision)."""
    broadcasts_compared: int = 0
    """Recorded ``/et/broadcast`` snapshots the replayed server also froze."""
    broadcast_max_abs_difference: float = float("nan")
    """Largest |b_replayed - b_recorded| over all compared snapshots: 0 when the replayed
    server froze exactly the recorded world estimate."""
    first_broadcast_difference: tuple[int, int] | None = None
    """``(episode, step)`` of the first snapshot that differs by more than 1e-9, if any."""
    missing_keys: tuple[tuple[int, int, int], ...] = ()
    """``(episode, step, agent)`` of the decisions counted in ``missing`` (first 10)."""


def read_messages(path: str | Path) -> Iterator[tuple[int, str, str, bytes]]:
    """``(log_time_ns, topic, type, raw bytes)`` in log-time order."""
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            yield message.log_time, channel.topic, schema.name, message.data


def header_stamp_ns(type_name: str, data: bytes) -> int:
    """The ``header.stamp`` of a recorded message with a header, in ns."""
    from rclpy.serialization import deserialize_message

    stamp = deserialize_message(data, message_class(type_name)).header.stamp
    return stamp.sec * 10**9 + stamp.nanosec


def _recorded(path: str | Path, topic: str, key: Callable, value: Callable) -> dict:
    """``{key(msg): value(msg)}`` of a recorded topic, the first message per key."""
    from mcap_ros2.reader import read_ros2_messages

    out = {}
    for item in read_ros2_messages(str(path), topics=[topic]):
        out.setdefault(key(item.ros_msg), value(item.ros_msg))
    return out


def recorded_decisions(path: str | Path) -> dict[tuple[int, int, int], np.ndarray]:
    """Each agent's recorded command, by ``(episode, step, agent)``."""
    return _recorded(
        path,
        absolute(AGENT_STEPS),
        lambda m: (m.episode, m.step, m.agent),
        lambda m: np.asarray(m.control, dtype=float),
    )


def recorded_broadcasts(path: str | Path) -> dict[tuple[int, int], np.ndarray]:
    """The server's recorded snapshots, by ``(episode, step)``."""
    return _recorded(
        path,
        absolute(BROADCAST),
        lambda m: (m.episode, m.step),
        lambda m: np.asarray(m.values, dtype=float),
    )


def replay(
    recording: str,
    policy: str,
    speed: float = 1.0,
    log_dir: str | None = None,
    task: str = "pushing",
    lockstep: bool = True,
) -> Comparison:
    """Replay ``recording``; with ``lockstep`` (recordings with ticks), a step is released only
    once every agent has decided the previous one, otherwise messages keep their timing.
    ``log_dir``: the nodes' logs (default ``runs/replay/logs``, relative to the current
    directory)."""
    from et_interfaces.msg import AgentStep, PayloadBroadcast
    from et_interfaces.srv import ResetEpisode
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    messages = [
        m
        for m in read_messages(recording)
        if m[1].startswith(REPLAYED) or m[1].endswith("/applied_cmd_vel")
    ]
    has_ticks = any(topic == absolute(TICK) for _, topic, _, _ in messages)
    lockstep = lockstep and has_ticks
    graph = Graph(
        GraphOptions(
            task=task, policy=policy, log_dir=log_dir or str(Path("runs") / "replay" / "logs")
        )
    )
    from et_core.config import load_task_config

    graph.config = load_task_config(task)
    graph.num_agents = n = graph.config.num_agents
    common = ["--ros-args", "-p", f"task:={task}"]
    server_args = [] if has_ticks else ["-p", "snapshot_trigger:=timer"]
    # Lockstep: no deadline matters, so nothing may be lost or late (reliable poses, a 1 s
    # answer budget); a timed replay keeps the deployment's best-effort poses and 50 ms budget.
    if lockstep:
        server_args += ["-p", "pose_reliability:=reliable"]
    agent_args = [
        "-p",
        f"request_budget_s:={REQUEST_BUDGET_S['lockstep' if lockstep else 'realtime']}",
    ]
    graph.start_process("server", [executable("et_server", "server_node"), *common, *server_args])
    for i in range(n):
        graph.start_process(
            f"agent_{i}",
            [
                executable("et_agent", "agent_node"),
                *common,
                "-p",
                f"agent_index:={i}",
                "-p",
                f"policy:={Path(policy).resolve()}",
                "-p",
                "dry_run:=true",
                *agent_args,
                "-r",
                f"__node:=et_agent_{i}",
            ],
        )
    graph.init_ros()
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    mocap = (
        reliable
        if lockstep
        else QoSProfile(depth=100, reliability=qos_profile_sensor_data.reliability)
    )
    decisions: dict[tuple[int, int, int], np.ndarray] = {}
    graph.node.create_subscription(
        AgentStep,
        absolute(AGENT_STEPS),
        lambda m: decisions.setdefault((m.episode, m.step, m.agent), np.asarray(m.control)),
        reliable,
    )
    broadcasts: dict[tuple[int, int], np.ndarray] = {}
    graph.node.create_subscription(
        PayloadBroadcast,
        absolute(BROADCAST),
        lambda m: broadcasts.setdefault((m.episode, m.step), np.asarray(m.values)),
        reliable,
    )
    recorded = recorded_decisions(recording)
    publishers = {}
    try:
        deadline = time.monotonic() + 60
        while not (
            graph.server_reset.service_is_ready()
            and graph.node.count_subscribers(absolute(BROADCAST)) >= n + 0
        ):
            if time.monotonic() > deadline or graph.failed_processes():
                raise RuntimeError(f"replay graph not ready: {graph.failed_processes()}")
            graph.spin_for(0.1)
        for _, topic, type_name, _ in messages:
            if topic not in publishers:
                # Poses as the simulator offers them (best effort, deep enough for a burst), or
                # reliable in lockstep.
                qos = mocap if topic.startswith("/vrpn_mocap/") else reliable
                publishers[topic] = graph.node.create_publisher(
                    message_class(type_name), topic, qos
                )
        graph.spin_for(1.5)  # let the new publishers match
        from et_interfaces.msg import StepTick
        from geometry_msgs.msg import PoseStamped
        from rclpy.serialization import deserialize_message

        # An episode's server reset must precede its first poses (the orchestrator reset the
        # server before the simulator placed the bodies): find each episode's start stamp.
        starts = {}
        for _, topic, _, data in messages:
            if topic == absolute(TICK):
                tick = deserialize_message(data, StepTick)
                if tick.step == 0:
                    stamp = tick.header.stamp.sec * 10**9 + tick.header.stamp.nanosec
                    starts.setdefault(stamp, tick.episode)
        if lockstep:
            # Causal order, as the lockstep simulator produced it: by stamp, a step's poses and
            # applied inputs before its tick. The recorder's log order is not causal (it may log
            # the next period's poses before a tick it received late).
            messages.sort(key=lambda m: (header_stamp_ns(m[2], m[3]), m[1] == absolute(TICK)))
        start_wall, start_log = time.monotonic(), messages[0][0] if messages else 0
        reset_episodes: set[int] = set()
        for log_time, topic, _, data in messages:
            due = start_wall + (log_time - start_log) * 1e-9 / speed
            while not lockstep and time.monotonic() < due:
                graph.rclpy.spin_once(graph.node, timeout_sec=max(0.0, due - time.monotonic()))
            if topic.startswith("/vrpn_mocap/") and starts:
                pose = deserialize_message(data, PoseStamped)
                episode = starts.get(pose.header.stamp.sec * 10**9 + pose.header.stamp.nanosec)
                if episode is not None and episode not in reset_episodes:
                    reset_episodes.add(episode)
                    if reset_episodes != {episode}:
                        # Let the previous episode's last poses (sent just before) reach the
                        # server first: processed after the reset, they would be differenced
                        # with the new episode's first pose (the bodies teleport at a reset).
                        graph.spin_for(0.5)
                    graph.call(graph.server_reset, ResetEpisode.Request(seed=0, episode=episode))
            publishers[topic].publish(data)  # the recorded CDR bytes, as they were sent
            if lockstep and topic == absolute(TICK):
                # As in the recorded run, nothing newer than step k is sent before every agent
                # decided step k (bounded wait: a missing decision is reported, not waited on).
                tick = deserialize_message(data, StepTick)
                wanted = [(tick.episode, tick.step, i) for i in range(n)]
                wanted = [k for k in wanted if k in recorded]
                wait_until = time.monotonic() + 5.0
                while time.monotonic() < wait_until and not all(k in decisions for k in wanted):
                    graph.rclpy.spin_once(graph.node, timeout_sec=0.01)
        # The last step has no following tick to wait on: give its decisions time to arrive.
        wait_until = time.monotonic() + 10.0
        while time.monotonic() < wait_until and not all(k in decisions for k in recorded):
            graph.spin_for(0.05)
        graph.spin_for(0.5)
    finally:
        graph.stop()
    diffs = [np.abs(decisions[k] - u).max() for k, u in recorded.items() if k in decisions]
    recorded_b = recorded_broadcasts(recording)
    b_diffs = {k: np.abs(broadcasts[k] - b).max() for k, b in recorded_b.items() if k in broadcasts}
    differing = sorted(k for k, d in b_diffs.items() if d > 1e-9)
    missing_keys = tuple(sorted(k for k in recorded if k not in decisions))
    return Comparison(
        steps_compared=len(diffs),
        max_abs_difference=float(max(diffs)) if diffs else float("nan"),
        median_abs_difference=float(np.median(diffs)) if diffs else float("nan"),
        missing=sum(1 for k in recorded if k not in decisions),
        identical_fraction=float(np.mean([d < 1e-6 for d in diffs])) if diffs else 0.0,
        broadcasts_compared=len(b_diffs),
        broadcast_max_abs_difference=float(max(b_diffs.values())) if b_diffs else float("nan"),
        first_broadcast_difference=differing[0] if differing else None,
        missing_keys=missing_keys[:10],
    )


def main(argv: list[str] | None = None, *, root: Path | None = None) -> int:
    """The replay command line; prints the comparison. ``root`` is the repository (default: the
    current directory): ``--policy`` defaults to ``<root>/policies/pushing-event``, the logs go
    to ``<root>/runs/replay/logs``. 0: decisions compared; 1: none could be."""
    root = Path.cwd() if root is None else root
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording")
    parser.add_argument("--policy", default=str(root / "policies" / "pushing-event"))
    parser.add_argument("--speed", type=float, default=1.0)
    parser.add_argument("--task", default="pushing")
    parser.add_argument(
        "--timed",
        action="store_true",
        help="keep the recorded timing even if an agent falls behind",
    )
    args = parser.parse_args(argv)
    result = replay(
        args.recording,
        args.policy,
        args.speed,
        log_dir=str(root / "runs" / "replay" / "logs"),
        task=args.task,
        lockstep=not args.timed,
    )
    print(
        f"compared {result.steps_compared} recorded decisions "
        f"({result.missing} not reproduced): |du| max {result.max_abs_difference:.2e}, "
        f"median {result.median_abs_difference:.2e}, identical "
        f"{100 * result.identical_fraction:.1f}%; {result.broadcasts_compared} broadcasts, "
        f"|db| max {result.broadcast_max_abs_difference:.2e}"
    )
    if result.missing_keys:
        print(f"not reproduced (episode, step, agent): {list(result.missing_keys)}")
    return 0 if result.steps_compared else 1
