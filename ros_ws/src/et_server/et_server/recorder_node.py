"""Recorder node: writes the graph's topics to an MCAP file, finalized on SIGINT/SIGTERM.

Subscribes (raw, so the CDR bytes are stored as sent) to every topic whose name starts with one
of ``topic_prefixes`` as topics appear in the graph, each with a QoS that matches its
publishers (best effort for sensor data, so reliable publishers match too).
"""

from __future__ import annotations

import importlib

from et_ros.main import run_nodes
from et_ros.params import declare
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from et_server.contract import RecorderParameters
from et_server.recording import McapRecorder

QOS_YAML = """- history: {history}
  depth: {depth}
  reliability: {reliability}
  durability: {durability}
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false
"""


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type``."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__("et_recorder")
        p = declare(self, RecorderParameters)
        self.output, self.prefixes = p.output, list(p.topic_prefixes)
        # Close a chunk this often: a SIGKILL loses at most this much (et_server recover).
        flush_period_s = p.flush_period_s
        self.recorder = McapRecorder(self.output)
        self.wall = Clock(clock_type=ClockType.SYSTEM_TIME)
        self.subscriptions_by_topic = {}
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.2, self.discover, clock=steady)
        self.create_timer(flush_period_s, self.recorder.flush, clock=steady)
        self.discover()
        self.get_logger().info(f"ready: recording {self.prefixes} to {self.output}")

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscriptions_by_topic or not types:
                continue
            if not any(topic.startswith(prefix) for prefix in self.prefixes):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            reliable = all(
                info.qos_profile.reliability == ReliabilityPolicy.RELIABLE for info in publishers
            )
            # Transient local where every publisher keeps a history (et_ros.qos.RELIABLE_PUBLISHED,
            # a latched e-stop): what was published before the publisher matched this reader is
            # recorded too. A volatile publisher would not match such a reader, hence "every".
            kept = all(
                info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                for info in publishers
            )
            # Reliable topics: keep all (never drop what the publisher guarantees).
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_ALL if reliable else HistoryPolicy.KEEP_LAST,
                depth=1000,
                reliability=ReliabilityPolicy.RELIABLE
                if reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if reliable and kept
                else DurabilityPolicy.VOLATILE,
            )
            type_name = types[0]
            # The publishers' offered QoS, as rosbag2 records it (so a replay offers the same:
            # a latched e-stop replays transient-local).
            offered = "".join(
                QOS_YAML.format(
                    history=int(info.qos_profile.history),
                    depth=int(info.qos_profile.depth),
                    reliability=int(info.qos_profile.reliability),
                    durability=int(info.qos_profile.durability),
                )
                for info in publishers
            )
            self.recorder.add_topic(topic, type_name, offered)
            self.subscriptions_by_topic[topic] = self.create_subscription(
                message_class(type_name),
                topic,
                lambda data, t=topic: self.on_message(t, data),
                qos,
                raw=True,
            )
            self.get_logger().info(f"recording {topic} [{type_name}]")

    def on_message(self, topic: str, data: bytes) -> None:
        now = self.wall.now().nanoseconds
        self.recorder.write(topic, data, now, now)


def finish_recording(node: RecorderNode) -> None:
    """The file is complete whatever stopped us."""
    node.recorder.finish()
    counts = ", ".join(f"{t} {c}" for t, c in sorted(node.recorder.counts.items()))
    print(f"et_recorder: wrote {node.output}: {counts}", flush=True)


def main(args: list[str] | None = None) -> None:
    # Half a second more after the stop: what the graph sent before it is recorded.
    run_nodes(
        "et_recorder",
        lambda: [RecorderNode()],
        args,
        on_exit=finish_recording,
        drain_s=0.5,
        executor="events",
    )


if __name__ == "__main__":
    main()
