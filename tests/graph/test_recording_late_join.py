"""The recorder records what a graph publisher sent before the two had matched.

Discovery reaches each process at its own pace: an agent can publish its step-0 decision
before its writer has matched the recorder's reader, even after the orchestrator has seen that
reader. The graph's reliable publishers keep a history (et_ros.qos.RELIABLE_PUBLISHED) and the
recorder asks for it, so such a message is recorded late instead of lost.
"""

from __future__ import annotations

import time

from et_graph.graph import Graph, GraphOptions, executable
from et_ros.qos import RELIABLE_PUBLISHED
from mcap_ros2.reader import read_ros2_messages


def test_messages_published_before_the_recorder_started_are_recorded(tmp_path):
    from std_msgs.msg import Int32

    graph = Graph(GraphOptions(policy="", log_dir=str(tmp_path / "logs")))
    recording = tmp_path / "late.mcap"
    try:
        graph.init_ros()
        kept = graph.node.create_publisher(Int32, "/et/kept", RELIABLE_PUBLISHED)
        for k in range(10):  # no recorder exists yet
            kept.publish(Int32(data=k))
        graph.start_process(
            "recorder",
            [executable("et_server", "recorder_node"), "--ros-args", "-p", f"output:={recording}"],
        )
        deadline = time.monotonic() + 30
        while graph.node.count_subscribers("/et/kept") < 1:
            graph.spin_for(0.1)
            assert time.monotonic() < deadline, "the recorder never subscribed"
        for k in range(10, 20):
            kept.publish(Int32(data=k))
            graph.spin_for(0.05)
        graph.spin_for(1.0)
    finally:
        graph.stop()
    values = [item.ros_msg.data for item in read_ros2_messages(str(recording), topics=["/et/kept"])]
    assert values == list(range(20))
