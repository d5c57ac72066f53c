"""Crash-safe recordings: a recorder killed with SIGKILL loses at most ~1 s, and `recover`
rewrites what it wrote into an MCAP that mcap's reader and rosbags open."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from et_graph.graph import Graph, GraphOptions, executable
from mcap_ros2.reader import read_ros2_messages

RATE_HZ = 50.0


def test_sigkilled_recording_loses_under_a_second_and_is_recovered(tmp_path):
    from std_msgs.msg import Int32

    graph = Graph(GraphOptions(policy="", log_dir=str(tmp_path / "logs")))
    recording = tmp_path / "killed.mcap"
    graph.start_process(
        "recorder",
        [executable("et_server", "recorder_node"), "--ros-args", "-p", f"output:={recording}"],
    )
    try:
        graph.init_ros()
        publisher = graph.node.create_publisher(Int32, "/et/counter", 1000)
        deadline = time.monotonic() + 30
        while graph.node.count_subscribers("/et/counter") < 1:  # the recorder found the topic
            publisher.publish(Int32(data=-1))
            graph.spin_for(0.1)
            assert time.monotonic() < deadline, "the recorder never subscribed"
        graph.spin_for(0.5)
        sent_at = {}
        for k in range(int(4.0 * RATE_HZ)):
            publisher.publish(Int32(data=k))
            sent_at[k] = time.monotonic()
            graph.spin_for(1.0 / RATE_HZ)
        graph.kill("recorder")  # SIGKILL: no summary, maybe a torn chunk
        killed_at = time.monotonic()
        graph.processes["recorder"].wait(10)
    finally:
        graph.stop()
    assert recording.stat().st_size > 0
    with pytest.raises(Exception):  # noqa: B017 - as it is, readers refuse the file
        list(read_ros2_messages(str(recording)))

    result = subprocess.run(
        [sys.executable, "-m", "et_server.recover", str(recording)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    recovered = recording.with_suffix(".recovered.mcap")
    assert f"-> {recovered}" in result.stdout
    values = [
        item.ros_msg.data
        for item in read_ros2_messages(str(recovered), topics=["/et/counter"])
        if item.ros_msg.data >= 0
    ]
    assert values == list(range(values[0], values[-1] + 1)), "a gap in the recovered messages"
    lost_s = killed_at - sent_at[values[-1]]
    print(f"SIGKILL lost the last {lost_s:.2f} s ({len(sent_at) - 1 - values[-1]} messages)")
    assert lost_s <= 1.0, f"the last {lost_s:.2f} s were lost"
    rosbags = pytest.importorskip("rosbags.highlevel")
    with rosbags.AnyReader([Path(recovered)]) as reader:
        counter = [c for c in reader.connections if c.topic == "/et/counter"]
        assert sum(1 for _ in reader.messages(connections=counter)) >= len(values)


def test_recover_refuses_what_is_not_a_recording(tmp_path):
    bogus = tmp_path / "notes.mcap"
    bogus.write_text("not an mcap file\n")
    result = subprocess.run(
        [sys.executable, "-m", "et_server.recover", str(bogus)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert "not an MCAP recording" in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_recover_keeps_every_flushed_chunk_whatever_the_cut(tmp_path):
    """A recording cut at any byte keeps, after recover, exactly the messages of its complete
    chunks: more bytes never recover fewer messages, and the whole file recovers all."""
    from et_server.recording import McapRecorder, recover
    from mcap.reader import make_reader
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Int32

    path = tmp_path / "full.mcap"
    recorder = McapRecorder(path)
    recorder.add_topic("/et/counter", "std_msgs/msg/Int32", "")
    for k in range(400):
        recorder.write("/et/counter", serialize_message(Int32(data=k)), k, k)
        if k % 50 == 49:
            recorder.flush()
    recorder.finish()
    data = path.read_bytes()
    previous = 0
    for cut in range(16, len(data) + 1, max(1, len(data) // 60)):
        (tmp_path / "cut.mcap").write_bytes(data[:cut])
        result = recover(tmp_path / "cut.mcap", tmp_path / "rec.mcap")
        with (tmp_path / "rec.mcap").open("rb") as stream:
            got = [m.log_time for _, _, m in make_reader(stream).iter_messages()]
        assert got == list(range(len(got))) and len(got) == result.messages
        assert len(got) % 50 == 0 and len(got) >= previous
        previous = len(got)
    result = recover(path, tmp_path / "rec.mcap")
    assert result.complete and result.messages == 400 and result.problem == ""
