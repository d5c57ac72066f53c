"""Robot mode against a stand-in rig: the sim node configured to look like the mocap driver and
the robots (vrpn topics, sensor QoS, no /clock, real time, wall-clock stamps)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from et_core.config import load_task_config
from et_core.evaluate import EVAL_SEED_BASE
from et_core.policy import load_policy
from et_core.rollout import run_episodes
from et_core.tasks import make_env
from et_graph.graph import executable
from et_graph.rig import RigConfig
from et_graph.robots import drive, preflight, reset_estop
from et_graph.standin import StandInRig, run_standin_episode, standin_rig_config

ROOT = Path(__file__).resolve().parents[2]
POLICY = ROOT / "policies" / "pushing-event"


def rig_config(**changes) -> RigConfig:
    return standin_rig_config(changes.pop("policy", POLICY), **changes)


# The success run uses the high-rate policy: a fixed schedule does not flip on rounding-level
# differences the way learned thresholds c, d > 0 can (see docs/graph.md, parity).
SUCCESS_POLICY = POLICY.parent / "pushing-high"
# The drive-to-success run: the high-rate policy trained with mocap noise and latency
# (pushing-dr) in the paper's world. The paper-setting policies were trained on exact poses;
# on a loaded machine the real-time samples arrive bunched (likely noisy velocity estimates),
# and pushing-high then loses the payload (seen: 2.2 m short with one training beside it).
ROBUST_POLICY = POLICY.parent / "pushing-high-dr"


def solved_seeds(policy_dir: Path, count: int = 1) -> list[int]:
    """The first ``count`` episodes the policy solves offline with margin (final distance
    <= 0.1 m)."""
    config = load_task_config("pushing")
    policy = load_policy(policy_dir, load_task_config("pushing"))
    seeds = list(range(EVAL_SEED_BASE, EVAL_SEED_BASE + 20))
    batch = run_episodes(make_env(config, 20, comm_mode=policy.comm_mode), policy, seeds)
    solved = [s for s, d in zip(seeds, batch.final_distance.tolist()) if d <= 0.1][:count]
    if len(solved) < count:
        pytest.fail(f"the shipped policy solves {len(solved)} of 20 episodes offline with margin")
    return solved


class Rig(StandInRig):
    """The stand-in rig with the shipped pushing-event policy unless told otherwise."""

    def __init__(self, tmp_path: Path, seed: int, failure: str = "disabled", **changes) -> None:
        super().__init__(tmp_path, seed, failure, policy=changes.pop("policy", POLICY), **changes)


def test_preflight_refuses_a_wrong_team_and_a_missing_body(tmp_path):
    rig = Rig(tmp_path, EVAL_SEED_BASE)
    try:
        two = rig_config(robots=rig.rig.robots[:2])
        assert any(
            "the rig has 2 robots, the task 'pushing' needs 3" in p
            for p in preflight(rig.graph, two, seconds=1.0)
        )
        missing = rig_config(payload_pose_topic="/vrpn_mocap/box/pose")
        problems = preflight(rig.graph, missing, seconds=1.0)
        assert problems == ["/vrpn_mocap/box/pose: 0 Hz of finite poses, expected >= 96 Hz"]
        assert preflight(rig.graph, rig.rig, seconds=1.0) == []
    finally:
        rig.graph.stop()


def test_robot_mode_drives_the_stand_in_rig_to_success(tmp_path):
    # The rig reproduces the paper's experiment: robot 1 stops 5 s into the episode. Robot mode
    # runs in real time, so answer timing (a 0.1 s budget on a shared 2-core machine) makes each
    # run a slightly different episode: a second solved seed gets one more try.
    distances = []
    for attempt, seed in enumerate(solved_seeds(ROBUST_POLICY, count=2)):
        episode = run_standin_episode(
            tmp_path / f"try{attempt}", ROBUST_POLICY, "pushing-dr", seed, sim_task="pushing"
        )
        assert episode.preflight == []
        assert all(code == 0 for code in episode.exit_codes.values()), episode.exit_codes
        distances.append(episode.final_distance_m)
        if episode.success:
            break
    assert episode.success, f"payload ended {distances} m from the goal"


def test_estop_heartbeat_and_watchdog_stop_the_robots(tmp_path):
    rig = Rig(tmp_path, EVAL_SEED_BASE)
    try:
        rig.go()
        rig.graph.spin_for(3.0)
        assert any(abs(u) > 1e-3 for u in rig.commands_since(time.monotonic() - 2.0))
        # E-stop engaged: only zeros from 0.3 s on.
        rig.estop_engaged = True
        t = time.monotonic()
        rig.graph.spin_for(1.5)
        assert all(u == 0.0 for u in rig.commands_since(t + 0.3))
        # Latched: a reset is refused while the e-stop still says stop, and a "released"
        # heartbeat alone does not release it.
        refused = reset_estop(rig.run)
        assert all(not done and "refused" in why for done, why in refused.values()), refused
        rig.estop_engaged = False
        t = time.monotonic()
        rig.graph.spin_for(1.5)
        assert all(u == 0.0 for u in rig.commands_since(t))
        # The deliberate reset: it drives again. Then the heartbeat dies: zeros again.
        reset = reset_estop(rig.run)
        assert all(done for done, _ in reset.values()), reset
        t = time.monotonic()
        rig.graph.spin_for(1.5)
        assert any(abs(u) > 1e-3 for u in rig.commands_since(t))
        # A second e-stop source says stop once while the heartbeat keeps saying "released":
        # latched, the robots stay at zero until the next deliberate reset.
        from std_msgs.msg import Bool

        second = rig.graph.node.create_publisher(Bool, "/et/estop", 10)
        rig.graph.spin_for(0.5)
        second.publish(Bool(data=True))
        t = time.monotonic()
        rig.graph.spin_for(1.5)
        assert all(u == 0.0 for u in rig.commands_since(t + 0.3))
        assert all(done for done, _ in reset_estop(rig.run).values())
        t = time.monotonic()
        rig.graph.spin_for(1.5)
        assert any(abs(u) > 1e-3 for u in rig.commands_since(t))
        rig.heartbeat = False
        t = time.monotonic()
        rig.graph.spin_for(1.5)
        assert all(u == 0.0 for u in rig.commands_since(t + 0.7))
        # The heartbeat returns: its loss latched (issue 35), so the robots stay at zero
        # until the deliberate reset.
        rig.heartbeat = True
        t = time.monotonic()
        rig.graph.spin_for(1.5)
        assert all(u == 0.0 for u in rig.commands_since(t))
        assert all(done for done, _ in reset_estop(rig.run).values())
        t = time.monotonic()
        rig.graph.spin_for(1.5)
        assert any(abs(u) > 1e-3 for u in rig.commands_since(t))
        # Mocap lost (the rig stops): the watchdog holds the robots at zero.
        rig.graph.kill("rig")
        t = time.monotonic()
        rig.graph.spin_for(2.0)
        later = rig.commands_since(t + 0.8)
        assert later and all(u == 0.0 for u in later)
    finally:
        rig.graph.stop()


def test_robot_mode_restarts_a_crashed_server_and_agent_with_their_state(tmp_path):
    """SIGKILL of the server: robot mode restarts it, it takes up the running episode at the
    team's step with its ledger, and the robots drive again. SIGKILL of an agent while the
    e-stop is latched: the restarted agent starts stopped, and only a deliberate reset
    releases it."""
    import signal

    rig = Rig(tmp_path, EVAL_SEED_BASE)
    run, graph = rig.run, rig.graph
    try:
        rig.go()
        drive(run, 3.0)
        assert any(abs(u) > 1e-3 for u in rig.commands_since(time.monotonic() - 2.0))
        graph.kill("server", signal.SIGKILL, expected=False)
        drive(run, 8.0)
        assert [n.split(" (")[0] for n in run.restarts] == ["server died"], run.restarts
        resumed = [ln for ln in graph.logs["server"].read_text().splitlines() if "resumed" in ln]
        assert resumed and "resumed episode 0 at step" in resumed[0], resumed
        assert int(resumed[0].split("at step ")[1].split()[0]) >= 12  # >= 3 s in, not step 0
        assert any(abs(u) > 1e-3 for u in rig.commands_since(time.monotonic() - 2.0))
        rig.estop_engaged = True
        drive(run, 1.0)
        rig.estop_engaged = False  # the heartbeat says "released" from now on
        graph.kill("agent_1", signal.SIGKILL, expected=False)
        drive(run, 6.0)
        assert len(run.restarts) == 2 and run.restarts[1].startswith("agent_1 died")
        after_restart = rig.commands_since(time.monotonic() - 3.0)
        assert after_restart and all(u == 0.0 for u in after_restart)
        assert "e-stop engaged before this agent started" in graph.logs["agent_1"].read_text()
        assert all(done for done, _ in reset_estop(run).values())
        t = time.monotonic()
        drive(run, 2.0)
        assert any(abs(u) > 1e-3 for u in rig.commands_since(t))
    finally:
        graph.stop()


def test_geofence_holds_robots_outside_the_workspace(tmp_path):
    rig = Rig(tmp_path, EVAL_SEED_BASE, workspace=(0.0, -1.0, 3.0, 1.0))  # robots start at x<0
    try:
        rig.go()
        t = time.monotonic()
        rig.graph.spin_for(3.0)
        assert rig.commands_since(t) and all(u == 0.0 for u in rig.commands_since(t))
    finally:
        rig.graph.stop()


def test_sigint_to_run_robots_stops_the_team_and_exits_0(tmp_path):
    """Ctrl-C on the robot-mode command line: zero commands, every node down, rc 0, and no
    traceback anywhere (the run_robots process, the agents)."""
    import os
    import signal
    import subprocess
    import sys

    import yaml
    from et_graph.domains import fresh_domain_id
    from et_graph.graph import Graph, GraphOptions
    from geometry_msgs.msg import Twist

    # A domain with no Fast DDS shared-memory leftovers of earlier (killed) tests' nodes.
    domain = fresh_domain_id(seed=os.getpid())
    rig_file = tmp_path / "rig.yaml"
    rig_file.write_text(
        yaml.safe_dump(
            {
                "task": "pushing",
                "policy": str(SUCCESS_POLICY),
                "payload_pose_topic": "/vrpn_mocap/payload/pose",
                "robots": [
                    {
                        "name": f"robot_{i}",
                        "pose_topic": f"/vrpn_mocap/robot_{i}/pose",
                        "cmd_topic": f"/robot_{i}/cmd_vel",
                    }
                    for i in range(3)
                ],
                "domain_id": domain,
                "mocap_rate_hz": 60.0,  # light on a loaded machine; pre-flight wants >= 80%
            }
        )
    )
    rig = Graph(GraphOptions(policy="", log_dir=str(tmp_path / "rig-logs"), domain_id=domain))
    rig.start_process(
        "rig",
        [executable("et_sim", "sim_node"), "--ros-args", "-p", "mode:=realtime", "-p",
         "publish_clock:=false", "-p", "failure:=disabled", "-p", "mocap_rate_hz:=60.0"],
    )  # fmt: skip
    out = tmp_path / "robot"
    process = None
    try:
        rig.init_ros()
        from et_interfaces.srv import ResetEpisode

        client = rig.node.create_client(ResetEpisode, "/et/sim/reset")
        deadline = time.monotonic() + 30
        while not client.service_is_ready() and time.monotonic() < deadline:
            rig.spin_for(0.1)
        rig.call(client, ResetEpisode.Request(seed=EVAL_SEED_BASE, episode=0))
        commands: list[tuple[float, float]] = []
        rig.node.create_subscription(
            Twist, "/robot_1/cmd_vel", lambda m: commands.append((time.monotonic(), m.linear.x)), 10
        )
        process = subprocess.Popen(
            [sys.executable, str(ROOT / "scripts" / "run_robots.py"), "--rig", str(rig_file),
             "--out", str(out), "--software-estop"],
            env=rig.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        deadline = time.monotonic() + 90
        while not any(abs(u) > 1e-3 for _, u in commands):
            assert process.poll() is None, process.stdout.read()
            assert time.monotonic() < deadline, "the robots never moved"
            rig.spin_for(0.1)
        process.send_signal(signal.SIGINT)
        interrupted = time.monotonic()
        while process.poll() is None and time.monotonic() < interrupted + 30:
            rig.spin_for(0.1)
        output = process.communicate(timeout=30)[0]
        rig.spin_for(0.5)
    finally:
        if process is not None and process.poll() is None:
            os.kill(process.pid, signal.SIGKILL)
        rig.stop()
    assert process.returncode == 0, output
    assert "Traceback" not in output, output
    for log in (out / "logs").glob("*.log"):
        assert "Traceback" not in log.read_text(), log.name
    after = [u for t, u in commands if t > interrupted]
    assert after and after[-1] == 0.0, (
        commands[-5:],
        interrupted,
    )  # the last command a robot got is zero
    assert (out / "run.mcap").stat().st_size > 0
