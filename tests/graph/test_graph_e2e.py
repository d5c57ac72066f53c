"""The real graph: separate node processes talking DDS on loopback, lockstep, MCAP read back."""

from __future__ import annotations

import subprocess
import time

import numpy as np
import pytest
import torch
from et_core.config import load_task_config
from et_core.evaluate import EVAL_SEED_BASE
from et_core.policy import load_policy
from et_core.rollout import run_episodes
from et_core.tasks import make_env
from et_graph.graph import DEAF_AFTER_S, Graph, GraphOptions, executable, read_recording
from mcap_ros2.reader import read_ros2_messages

SEED = EVAL_SEED_BASE + 5


def _offline(policy_dir, seed):
    config = load_task_config("pushing")
    env = make_env(config, 1, comm_mode="event", dtype=torch.float64)
    return run_episodes(env, load_policy(policy_dir, config), [seed])


@pytest.fixture
def graph(request, tmp_path, tiny_pushing_policy):
    options = GraphOptions(
        policy=str(tiny_pushing_policy),
        record=str(tmp_path / "run.mcap"),
        log_dir=str(tmp_path / "logs"),
    )
    if getattr(request, "param", None) == "reliable_poses":
        # A mocap stream with reliable QoS (some drivers offer it), read reliably by the
        # server: nothing may be dropped, however loaded the machine.
        options.pose_reliability = "reliable"
    if getattr(request, "param", None) == "realtime":
        options.mode = "realtime"
    g = Graph(options)
    g.start()
    yield g
    g.stop()


@pytest.mark.parametrize("graph", ["reliable_poses"], indirect=True)
def test_one_episode_end_to_end_matches_offline_and_is_recorded(graph, tiny_pushing_policy):
    graph.wait_ready()
    report = graph.run_episode(0, SEED)
    codes = graph.stop()
    assert all(code == 0 for code in codes.values()), codes
    offline = _offline(tiny_pushing_policy, SEED)
    # Nothing degraded the run (a late answer, a frozen-without-pose snapshot would say so) ...
    warnings = graph.log_warnings()
    assert warnings == [], "\n".join(warnings[:20])
    decided = [
        m.ros_msg for m in read_ros2_messages(graph.options.record, topics=["/et/agent_steps"])
    ]
    assert [(m.step, m.agent, m.missed_fields) for m in decided if m.missed_fields] == []
    # ... so lockstep with exact mocap is the same episode as the batched simulator.
    assert report.performance == pytest.approx(offline.performance.item(), abs=1e-3)
    assert report.comm_cost == int(offline.comm_cost.item())
    assert report.success == bool(offline.success.item())
    assert report.comm_cost == report.fields_returned  # charged == actually returned
    assert report.lost_agents == []

    recording = read_recording(graph.options.record)
    counts = recording["counts"]
    steps = 150
    assert recording["tick_steps"] == [(0, k) for k in range(steps + 1)]
    assert counts["/et/broadcast"] >= steps  # re-sent when an agent has not asked yet
    # Every agent decided every step once (a decision may be re-sent while the sim waits).
    assert sorted({(m.step, m.agent) for m in decided}) == [
        (k, i) for k in range(steps) for i in range(3)
    ]
    assert counts["/et/comm_events"] == 3 * steps
    assert counts["/et/episode_result"] == 1
    for robot in range(3):
        assert counts[f"/robot_{robot}/cmd_vel"] >= steps
    poses_expected = steps * 30 + 1  # 120 Hz over 37.5 s, t = 0 included
    for body in ("payload", "robot_0", "robot_1", "robot_2"):
        # Reliable poses here: every sample is recorded (a re-sent step adds duplicates).
        assert counts[f"/vrpn_mocap/{body}/pose"] >= poses_expected
    stamps = {round(t, 6) for t, _, _ in recording["payload"]}
    assert len(stamps) == poses_expected
    first_t, first_x, first_y = recording["payload"][0]
    assert (first_x, first_y) == pytest.approx((0.0, 0.0), abs=1e-9)
    last_t, last_x, last_y = recording["payload"][-1]
    assert last_t - first_t == pytest.approx(37.5, abs=1e-6)
    final = np.hypot(2.5 - last_x, 0.0 - last_y)
    assert final == pytest.approx(report.final_distance_m, abs=1e-6)


def test_recording_reads_with_an_independent_reader(graph):
    rosbags = pytest.importorskip("rosbags.highlevel")
    graph.wait_ready()
    graph.run_episode(0, SEED)
    graph.stop()
    from pathlib import Path

    with rosbags.AnyReader([Path(graph.options.record)]) as reader:
        connections = {c.topic: c for c in reader.connections}
        assert "/vrpn_mocap/payload/pose" in connections
        ticks = [c for c in reader.connections if c.topic == "/et/tick"]
        decoded = [
            reader.deserialize(raw, conn.msgtype)
            for conn, _, raw in reader.messages(connections=ticks)
        ]
    assert sorted({m.step for m in decoded}) == list(range(151))


def test_killed_agent_stops_its_robot_and_the_rest_go_on(graph):
    graph.wait_ready()
    report = graph.run_episode(0, SEED, kill_at=("agent_2", 40))
    codes = graph.stop()
    assert report.lost_agents == [2]
    assert codes["agent_2"] != 0  # killed
    assert all(code == 0 for name, code in codes.items() if name != "agent_2"), codes
    recording = read_recording(graph.options.record)
    # Best-effort mocap QoS here (the vrpn_mocap default): most samples arrive.
    assert recording["counts"]["/vrpn_mocap/payload/pose"] > 0.5 * 4501
    # The episode ran to its end, and the recorder recorded it all.
    assert recording["tick_steps"] == [(0, k) for k in range(151)]
    # Decisions, not messages: the simulator re-sends the tick it waits on (for agent 2, up to
    # lockstep_timeout_s) and the living agents publish their decision again each time.
    from mcap_ros2.reader import read_ros2_messages

    decided: dict[int, set[int]] = {0: set(), 1: set(), 2: set()}
    for item in read_ros2_messages(graph.options.record, topics=["/et/agent_steps"]):
        decided[item.ros_msg.agent].add(item.ros_msg.step)
    assert decided[0] == decided[1] == set(range(150))  # step 150 is the last pose
    assert decided[2] and max(decided[2]) < 40 + 2  # killed at step 40


def test_policy_for_the_wrong_task_is_refused(tiny_transport_policy, tmp_path):
    result = subprocess.run(
        [
            executable("et_agent", "agent_node"),
            "--ros-args",
            "-p",
            "task:=pushing",
            "-p",
            f"policy:={tiny_transport_policy}",
            "-p",
            "agent_index:=0",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2
    assert (
        "the policy is for task 'transport'" in result.stderr and "not 'pushing'" in result.stderr
    )


@pytest.mark.parametrize("graph", ["reliable_poses"], indirect=True)
def test_replay_reproduces_the_recorded_decisions(graph, tiny_pushing_policy, tmp_path):
    # Reliable poses: a recording with dropped samples replays different snapshots.
    from et_graph.replay import replay

    graph.wait_ready()
    graph.run_episode(0, SEED)
    graph.run_episode(1, SEED + 1)  # an episode boundary: the bodies teleport
    graph.stop()
    result = replay(
        graph.options.record,
        str(tiny_pushing_policy),
        speed=1.0,
        log_dir=str(tmp_path / "replay_logs"),
    )
    assert result.missing == 0 and result.steps_compared == 2 * 3 * 150, result.missing_keys
    # Same poses in causal order, same policy: the server freezes the same snapshots and every
    # agent makes the same decision, bit for bit.
    assert result.broadcasts_compared == 2 * 150
    assert result.broadcast_max_abs_difference == 0.0, result.first_broadcast_difference
    assert result.identical_fraction == 1.0 and result.max_abs_difference == 0.0


def test_bad_input_is_rejected_and_the_graph_goes_on(graph, tiny_pushing_policy):
    """Malformed requests and a NaN pose over DDS: clear rejections, nodes alive, recorded."""
    from et_interfaces.srv import RequestFields
    from geometry_msgs.msg import PoseStamped

    graph.wait_ready()
    client = graph.node.create_client(RequestFields, "/et/request_fields/robot_0")
    graph.run_episode(0, SEED)  # a snapshot exists from now on
    bad = [
        (
            RequestFields.Request(
                requester=9, step=150, agent_mask=[True] * 3, field_mask=[True] * 6
            ),
            "unknown requester id 9",
        ),
        (
            RequestFields.Request(
                requester=0, step=149, agent_mask=[True] * 2, field_mask=[True] * 6
            ),
            "agent_mask has length 2, expected N = 3",
        ),
        (
            RequestFields.Request(
                requester=0, step=7, agent_mask=[True] * 3, field_mask=[True] * 6
            ),
            "request for step 7",
        ),
        (  # a spoof: agent 1's identity on agent 0's service
            RequestFields.Request(
                requester=1, step=149, agent_mask=[True] * 3, field_mask=[True] * 6
            ),
            "requester id 1 on agent 0's request service",
        ),
    ]
    for request, message in bad:
        answer = graph.call(client, request)
        assert not answer.accepted and message in answer.error
        assert list(answer.values) == [-1.0] * 24  # nothing delivered
    nan_pose = PoseStamped()
    nan_pose.header.frame_id = "world"
    nan_pose.pose.position.x = float("nan")
    publisher = graph.node.create_publisher(PoseStamped, "/vrpn_mocap/robot_1/pose", 10)
    for _ in range(5):
        publisher.publish(nan_pose)
        graph.spin_for(0.1)
    for absurd in ((1e300, 0.0), (float("nan"), 0.0)):  # refused by both, named
        with pytest.raises(RuntimeError, match="goal"):
            graph.set_goal(*absurd)
    graph.set_goal(2.0, 0.5)  # the goal service of simulator and server
    from et_interfaces.srv import ResetEpisode

    repeated = []

    def repeat_the_reset(step: int) -> None:
        # What a caller does when the first answer was lost: ask again mid-episode.
        if step >= 20 and not repeated:
            request = ResetEpisode.Request(seed=SEED + 1, episode=1)
            repeated.append(graph.call(graph.sim_reset, request).message)

    # The graph still runs a whole episode, and the repeated reset does not restart it (agents
    # that decided step 0 would ignore it again, and be declared lost).
    report = graph.run_episode(1, SEED + 1, on_step=repeat_the_reset)
    codes = graph.stop()
    assert all(code == 0 for code in codes.values()), codes
    assert len(repeated) == 1 and "already running" in repeated[0], repeated
    assert report.lost_agents == [] and report.comm_cost == report.fields_returned
    recording = read_recording(graph.options.record)
    assert recording["tick_steps"][-1] == (1, 150)
    server_log = graph.logs["server"].read_text()
    assert "non-finite pose" in server_log and "unknown requester id 9" in server_log

    nan_recorded = sum(
        1
        for item in read_ros2_messages(graph.options.record, topics=["/vrpn_mocap/robot_1/pose"])
        if item.ros_msg.pose.position.x != item.ros_msg.pose.position.x
    )
    assert nan_recorded >= 1  # the bad message itself is in the recording
    rejected = [
        item.ros_msg
        for item in read_ros2_messages(graph.options.record, topics=["/et/comm_events"])
        if not item.ros_msg.accepted
    ]
    assert len(rejected) >= 4


@pytest.mark.parametrize(
    ("package", "node", "parameter", "message"),
    [
        (
            "et_server",
            "server_node",
            "pose_queue_depth:=0",
            "Parameter pose_queue_depth out of range",
        ),
        ("et_server", "server_node", "pose_reliability:=reliabel", "pose_reliability must be"),
        ("et_agent", "agent_node", "request_budget_s:=0.0", "Parameter request_budget_s out of"),
        ("et_sim", "sim_node", "teams:=0", "Parameter teams out of range"),
        ("et_sim", "sim_node", "speed:=abc", "Trying to set parameter 'speed' to 'abc'"),
        ("et_server", "recorder_node", "flush_period_s:=0.0", "flush_period_s out of range"),
        ("et_sim", "sim_node", "pose_reliability:=besteffort", "pose_reliability must be"),
        ("et_sim", "sim_node", "task:=pushin", "unknown task 'pushin'"),
    ],
)
def test_a_bad_parameter_is_named_and_the_node_exits_2(package, node, parameter, message):
    result = subprocess.run(
        [executable(package, node), "--ros-args", "-p", parameter],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2, result.stderr[-2000:]
    assert message in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_every_node_parameter_is_described_and_read_only(tmp_path):
    """A parameter that is read once at start-up says so: rclpy refuses a change at run time
    (it used to be accepted and ignored), and `ros2 param describe` shows what it means."""
    from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters
    from rclpy.parameter import Parameter

    graph = Graph(GraphOptions(policy="", log_dir=str(tmp_path / "logs")))
    graph.start_process(
        "recorder",
        [executable("et_server", "recorder_node"), "--ros-args", "-p",
         f"output:={tmp_path / 'r.mcap'}"],
    )  # fmt: skip
    try:
        graph.init_ros()
        listing = graph.node.create_client(ListParameters, "/et_recorder/list_parameters")
        deadline = time.monotonic() + 30
        while not listing.service_is_ready() and time.monotonic() < deadline:
            graph.spin_for(0.1)
        names = [
            n
            for n in graph.call(listing, ListParameters.Request()).result.names
            if n not in ("use_sim_time", "start_type_description_service")
        ]
        assert set(names) == {"output", "topic_prefixes", "flush_period_s"}, names
        describe = graph.node.create_client(DescribeParameters, "/et_recorder/describe_parameters")
        answer = graph.call(describe, DescribeParameters.Request(names=names))
        for descriptor in answer.descriptors:
            assert descriptor.description and descriptor.read_only, descriptor
        flush = next(d for d in answer.descriptors if d.name == "flush_period_s")
        assert flush.floating_point_range[0].from_value == pytest.approx(0.01)
        setter = graph.node.create_client(SetParameters, "/et_recorder/set_parameters")
        change = Parameter("flush_period_s", value=2.0).to_parameter_msg()
        result = graph.call(setter, SetParameters.Request(parameters=[change])).results[0]
        assert not result.successful and "read-only" in result.reason
    finally:
        graph.stop()


def test_two_teams_with_agents_sharing_a_process_each_play_their_offline_episode(
    tmp_path, tiny_pushing_policy
):
    """The scaling layout of the benchmark: 2 teams of 3 in one world, 3 agent nodes per
    process, a server per team; team t plays seed + t, exactly as offline."""
    options = GraphOptions(
        policy=str(tiny_pushing_policy),
        log_dir=str(tmp_path / "logs"),
        teams=2,
        agents_per_process=3,
        pose_reliability="reliable",
    )
    graph = Graph(options)
    graph.start()
    try:
        graph.wait_ready()
        graph.run_episode(0, SEED)
        reports = graph.team_reports[0]
    finally:
        codes = graph.stop()
    assert all(code == 0 for code in codes.values()), codes
    assert sorted(codes) == ["agents_0", "agents_1", "server_team_0", "server_team_1", "sim"]
    warnings = graph.log_warnings()
    assert warnings == [], "\n".join(warnings[:20])
    for team, report in enumerate(reports):
        offline = _offline(tiny_pushing_policy, SEED + team)
        assert report.seed == SEED + team and report.lost_agents == []
        assert report.performance == pytest.approx(offline.performance.item(), abs=1e-3)
        assert report.comm_cost == int(offline.comm_cost.item()) == report.fields_returned


def test_a_re_sent_tick_brings_the_step_and_its_decisions_back(graph):
    """The lockstep recovery of a lost decision, over DDS: the simulator re-sends the tick of
    the step it waits on, the server passes its broadcast on again, and agents that decided
    that step publish the same decision again."""
    from et_interfaces.msg import AgentStep, PayloadBroadcast, StepTick
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    graph.wait_ready()
    graph.run_episode(0, SEED)
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    decisions, broadcasts = [], []
    node = graph.node
    node.create_subscription(AgentStep, "/et/agent_steps", decisions.append, reliable)
    node.create_subscription(
        PayloadBroadcast,
        "/et/broadcast",
        lambda m: broadcasts.append((m.episode, m.step)),
        reliable,
    )
    tick_pub = node.create_publisher(StepTick, "/et/tick", reliable)
    graph.spin_for(1.5)  # let the new endpoints match
    assert decisions == [] and broadcasts == []  # the episode is over: all quiet
    tick_pub.publish(StepTick(episode=0, step=149))  # the last step the agents decided
    graph.spin_for(1.5)
    assert (0, 149) in broadcasts
    assert sorted(m.agent for m in decisions) == [0, 1, 2]
    assert all((m.episode, m.step) == (0, 149) for m in decisions)
    recorded = {}
    graph.stop()
    for item in read_ros2_messages(graph.options.record, topics=["/et/agent_steps"]):
        m = item.ros_msg
        recorded.setdefault((m.episode, m.step, m.agent), list(m.control))
    for m in decisions:  # the same decision, not a new one
        assert list(m.control) == recorded[(0, 149, m.agent)]


@pytest.mark.parametrize("graph", ["reliable_poses"], indirect=True)
def test_hostile_poses_and_a_spoofed_request_change_nothing(graph, tiny_pushing_policy):
    """A rogue node mid-episode over DDS: implausible payload poses (non-finite, negative
    stamp, zero quaternion, stamped far ahead of the simulator's clock, 1e12 m away, out of
    order), each rejected and counted by reason on /diagnostics; and a field request for the
    running step on agent 0's service claiming to be agent 1, refused and not charged. The
    episode is still the offline one exactly: no track frozen, no snapshot changed, agent 1
    served as itself."""
    from diagnostic_msgs.msg import DiagnosticArray
    from et_core.mocap import REJECTION_REASONS
    from et_interfaces.srv import RequestFields
    from geometry_msgs.msg import PoseStamped

    graph.wait_ready()
    rogue = graph.node.create_publisher(PoseStamped, "/vrpn_mocap/payload/pose", 10)
    diagnostics: list[DiagnosticArray] = []
    graph.node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
    from rosgraph_msgs.msg import Clock

    clock = []
    graph.node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock), 10)
    payload_stamps = []
    graph.node.create_subscription(
        PoseStamped,
        "/vrpn_mocap/payload/pose",
        lambda m: payload_stamps.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9),
        10,
    )

    def pose(stamp_s: float, x: float = 0.0, quaternion_w: float = 1.0) -> PoseStamped:
        msg = PoseStamped()
        msg.header.frame_id = "world"
        msg.header.stamp.sec = int(stamp_s)
        msg.header.stamp.nanosec = round((stamp_s - int(stamp_s)) * 1e9)
        msg.pose.position.x = x
        msg.pose.orientation.w = quaternion_w
        return msg

    negative = pose(0.0)
    negative.header.stamp.sec = -5

    def inject(step: int) -> None:
        if step != 40:
            return
        # Drain what is queued first: on a loaded machine this process's view of the
        # simulator can lag by more than the jump sample's margin, which then arrives older
        # than the payload's last pose and is counted as out of order instead.
        for _ in range(500):  # each call runs at most one ready callback
            graph.rclpy.spin_once(graph.node, timeout_sec=0.0)
        now = max(clock[-1].sec + clock[-1].nanosec * 1e-9, max(payload_stamps, default=0.0))
        for msg in (
            pose(now, x=float("nan")),
            negative,
            pose(now, quaternion_w=0.0),
            pose(now + 1e6),  # far ahead of the simulator's clock
            pose(now + 0.4, x=1e12),  # newer than the last pose, within the clock check: a jump
            pose(0.0),  # older than the payload's last pose
        ):
            rogue.publish(msg)
        spoof = RequestFields.Request(
            requester=1, step=step, agent_mask=[True] * 3, field_mask=[True] * 6
        )
        spoofed.append(graph.call(spoofer, spoof))
        graph.spin_for(0.3)

    spoofer = graph.node.create_client(RequestFields, "/et/request_fields/robot_0")
    spoofed = []
    report = graph.run_episode(0, SEED, on_step=inject)
    assert len(spoofed) == 1 and not spoofed[0].accepted
    assert "requester id 1 on agent 0's request service" in spoofed[0].error
    assert list(spoofed[0].values) == [-1.0] * 24
    graph.spin_for(1.5)  # the next /diagnostics
    offline = _offline(tiny_pushing_policy, SEED)
    assert report.performance == pytest.approx(offline.performance.item(), abs=1e-3)
    assert report.comm_cost == int(offline.comm_cost.item())
    statuses = [s for array in diagnostics for s in array.status if s.hardware_id == "payload"]
    assert statuses, "no /diagnostics from the server"
    counts = {kv.key: int(kv.value) for kv in statuses[-1].values}
    missing = [reason for reason in REJECTION_REASONS if counts.get(reason, 0) < 1]
    assert not missing, f"not counted: {missing}; all counts: {counts}"
    assert counts["track restarts"] == 0
    codes = graph.stop()
    assert all(code == 0 for code in codes.values()), codes
    server_log = graph.logs["server"].read_text()
    for reason in REJECTION_REASONS:
        assert f"rejected ({reason}, 1 so far)" in server_log, reason
    assert "already requested" not in server_log
    assert report.comm_cost == report.fields_returned


@pytest.mark.parametrize("graph", ["reliable_poses"], indirect=True)
def test_a_request_flood_on_one_service_spares_the_other_agents(graph, tiny_pushing_policy):
    """A rogue client floods agent 0's request service with 500 bad requests/s for 4 s during
    a lockstep episode (2,000 in all, bounded, loopback): each is refused, or dropped and
    counted as rate limited (none silently), the events and the log stay bounded, and the
    agents whose services were not flooded miss no answer. (Agent 0's own requests queue behind the flood on its service and
    can miss their 1 s budget: 2 of 150 steps on 2026-12-17, none since the server spins in the
    EventsExecutor (2026-12-18, commit 3d1655b); on robots SROS2 keeps rogues off it.)"""
    from diagnostic_msgs.msg import DiagnosticArray
    from et_core.names import request_service
    from et_graph.flood import RequestFlood, missed_answers

    graph.wait_ready()
    flood = RequestFlood(graph.node, request_service("robot_0"), rate_hz=500.0, count=2000)
    diagnostics: list[DiagnosticArray] = []
    graph.node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
    report = graph.run_episode(0, SEED, on_step=lambda step: step >= 10 and flood.start())

    def counts() -> dict[str, int]:
        statuses = [s for a in diagnostics for s in a.status if "requests robot_0" in s.name]
        return {kv.key: int(kv.value) for kv in statuses[-1].values} if statuses else {}

    deadline = time.monotonic() + 20
    while counts().get("rejected", 0) < 2000 and time.monotonic() < deadline:
        graph.spin_for(0.1)
    flood.stop()
    graph.spin_for(1.5)
    codes = graph.stop()
    assert all(code == 0 for code in codes.values()), codes
    # None dropped silently: each is answered (refused) or, beyond the endpoint's budget per
    # step (rate limited), possibly dropped unanswered and counted.
    assert len(flood.sent) == 2000 and counts()["rejected"] == 2000
    assert counts()["rate limited"] > 0
    assert 0 < counts()["dropped"] <= counts()["rate limited"]
    assert len(flood.answered) == 2000 - counts()["dropped"]
    assert not any(a.accepted for a in flood.answered)
    assert report.lost_agents == [] and report.comm_cost == report.fields_returned
    misses = missed_answers(graph.options.record, num_agents=3)
    assert [m.missed_steps for m in misses[1:]] == [[], []]
    print(f"agent 0 missed answers at {misses[0].missed_steps} of {misses[0].requests} requests")
    events = sum(1 for _ in read_ros2_messages(graph.options.record, topics=["/et/comm_events"]))
    assert events < 3 * 150 + 4 * 150  # the agents' events + at most the budget per step
    server_log = graph.logs["server"].read_text()
    assert server_log.count("rejected (") <= 30  # once a second, not once a request


def _episode_with_a_server_crash(graph, at_step: int, at_kill=lambda: None):
    """Episode 0 with the server SIGKILLed at step ``at_step``; checks the orchestrator
    restarted it (named in the report, no robot lost). Returns the report, the kill's wall
    time (as the node logs and the recorder stamp), the restarted server's "resumed" log line
    and that line's wall time."""
    killed: list[float] = []

    def crash(step: int) -> None:
        if step >= at_step and not killed:
            killed.append(time.time())
            graph.kill("server", expected=False)
            at_kill()

    report = graph.run_episode(0, SEED, on_step=crash)
    # One restart; or, when the restarted server stayed deaf to DDS, a second one (noted).
    assert report.restarts[0].startswith("server died") and len(report.restarts) in (1, 3), report
    # ... as a DDS participant id of its own, not on its dead predecessor's port.
    assert "as DDS participant 31" in report.restarts[0], report
    assert report.lost_agents == []
    log = graph.logs["server"].read_text()
    resumed = next(line for line in log.splitlines() if "resumed episode 0 at step" in line)
    return report, killed[0], resumed, float(resumed.split("[")[2].split("]")[0])


def test_a_crashed_server_is_restarted_and_resumes_with_its_ledger(graph):
    """SIGKILL of the server mid-episode (a crash, not a deliberate stop): the orchestrator
    restarts it, it resumes the running episode from the simulator's tick with the cost ledger
    it had when it died, no robot is declared lost, and the report names the restart."""
    from pathlib import Path

    from et_server.server_logic import ServerState

    graph.wait_ready()
    state_file = Path(graph.options.log_dir).resolve() / "server.state.json"
    at_death = []

    def at_kill() -> None:
        graph.processes["server"].wait(timeout=10)
        at_death.append(ServerState.load(str(state_file)).ledger)

    report, killed_s, resumed, resumed_at = _episode_with_a_server_crash(graph, 60, at_kill)
    resumed_step = int(resumed.split("at step ")[1].split()[0])
    print(f"server killed -> episode resumed in {resumed_at - killed_s:.2f} s")
    # Target 5 s; loaded CI machines are slower, and a deaf restart costs DEAF_AFTER_S more.
    assert resumed_at - killed_s <= 10.0 + (DEAF_AFTER_S if len(report.restarts) > 1 else 0)
    codes = graph.stop()
    assert all(code == 0 for code in codes.values()), codes
    recording = read_recording(graph.options.record)
    assert recording["tick_steps"][-1] == (0, 150)

    # The ledger survived exactly: the restarted server starts from what the killed one had
    # charged (its state file at the moment of death), not from zero.
    before = at_death[0]
    assert before.episode_cost > 0
    assert f"(C = {before.episode_cost} so far)" in resumed
    # Every answer event is backed by a charge. The killed server's last events may die with
    # it before DDS delivers them (seen on a loaded machine: 68 fields), never the other way.
    received: dict[int, int] = {}
    for m in read_ros2_messages(graph.options.record, topics=["/et/comm_events"]):
        if m.ros_msg.accepted and m.ros_msg.episode == 0:
            received[m.ros_msg.step] = received.get(m.ros_msg.step, 0) + m.ros_msg.fields_returned
    for step in range(resumed_step):
        assert received.get(step, 0) <= before.step_costs.get(step, 0), step
    # The restarted server charged what it answered. Its first events can go out before the
    # recorder has discovered the new process (CI saw 48 fields so), so the per-step ledger
    # (its state file at the end) is compared with the events from the step after the first
    # recorded one on, up to one request retried across the crash.
    final = ServerState.load(str(state_file)).ledger
    assert final.episode_cost == report.comm_cost > before.episode_cost
    first = min(step for step in received if step >= resumed_step)
    later = range(first + 1, 150)
    charged_later = sum(final.step_costs.get(step, 0) for step in later)
    answered_later = sum(received.get(step, 0) for step in later)
    assert charged_later > 0
    assert answered_later <= charged_later <= answered_later + 3 * 6, (
        charged_later,
        answered_later,
    )


@pytest.mark.parametrize("graph", ["realtime"], indirect=True)
def test_in_real_time_the_robots_stop_while_the_server_is_down_and_drive_again(graph):
    """Real time (the simulator does not wait): SIGKILL of the server at step 40. While it is
    down the agents get no broadcast, so each robot is at zero within the agent's stale
    timeout (0.5 s) plus a control period; the orchestrator restarts the server, which takes
    up the running episode at the simulator's tick, and the robots drive again."""
    from mcap_ros2.reader import read_ros2_messages as read

    graph.wait_ready()
    _, kill_s, _, resumed_at = _episode_with_a_server_crash(graph, 40)
    codes = graph.stop()
    assert all(code == 0 for code in codes.values()), codes
    assert read_recording(graph.options.record)["tick_steps"][-1] == (0, 150)
    for robot in range(3):
        commands = [
            (m.log_time_ns * 1e-9, abs(m.ros_msg.linear.x) + abs(m.ros_msg.angular.z))
            for m in read(graph.options.record, topics=[f"/robot_{robot}/cmd_vel"])
        ]
        down = [(t, u) for t, u in commands if kill_s + 0.5 + 0.25 + 0.5 < t < resumed_at]
        zero_from = next(t for t, u in commands if t > kill_s and u == 0.0)
        print(f"robot {robot}: zero {zero_from - kill_s:.2f} s after the kill, "
              f"server back after {resumed_at - kill_s:.2f} s")  # fmt: skip
        assert zero_from - kill_s <= 0.5 + 0.25 + 0.5  # stale timeout + a period + slack
        assert all(u == 0.0 for _, u in down)  # no command but zero while it is down
        assert any(u > 0.0 for t, u in commands if t > resumed_at + 1.0)  # driving again


def test_a_crashed_recorder_is_not_restarted_over_its_file(graph):
    """Only servers and agents are restarted: a new recorder would reopen (and wipe) the file
    the killed one wrote; the episode goes on, and what was flushed is recoverable."""
    from et_server.recording import recover

    graph.wait_ready()
    killed = []

    def crash(step: int) -> None:
        if step >= 30 and not killed:
            killed.append(step)
            graph.kill("recorder", expected=False)

    report = graph.run_episode(0, SEED, on_step=crash)
    assert killed and report.restarts == [] and report.lost_agents == []
    assert graph.processes["recorder"].poll() is not None  # still down: not restarted
    graph.stop()
    recovered = recover(graph.options.record, graph.options.record + ".recovered.mcap")
    assert recovered.messages > 0 and not recovered.complete
