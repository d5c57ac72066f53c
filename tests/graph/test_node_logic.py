"""What the nodes' callbacks hand to plain classes (time passed in): the simulator's stepping,
the server's freeze/resend cycle, episode keeping and diagnostics, the agent's decision."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from et_core.config import load_task_config
from et_server.contract import ServerParameters
from et_server.cycle import FreezeCycle
from et_server.diagnostics import Diagnostics
from et_server.episodes import EpisodeKeeper
from et_server.server_logic import ObservationServer, ServerState
from et_sim.contract import SimParameters
from et_sim.sim_logic import Simulation
from et_sim.stepping import Stepper, Team

BODIES = ["payload", "robot_0", "robot_1", "robot_2"]


class Log:
    """An rclpy logger's calls, recorded."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, msg, **_):
        self.lines.append(("info", msg))

    def warning(self, msg, **_):
        self.lines.append(("warning", msg))

    def error(self, msg, **_):
        self.lines.append(("error", msg))


class Out:
    """A StepOutput that records what would be published."""

    def __init__(self) -> None:
        self.events: list[tuple] = []

    def poses(self, stamp, poses, team):
        self.events.append(("poses", round(stamp, 9), team.index))

    def clock(self, stamp):
        self.events.append(("clock", round(stamp, 9)))

    def team_step(self, team, resend):
        self.events.append(("step", team.sim.step, resend))


@pytest.fixture
def pushing():
    return load_task_config("pushing")


def _stepper(config, teams=1, **params):
    sims = [Simulation(config) for _ in range(teams)]
    names = [f"robot_{i}" for i in range(config.num_agents)]
    team_list = [Team.of(t, teams, "payload", names, 3.0, sims[t]) for t in range(teams)]
    out, log = Out(), Log()
    return Stepper(team_list, out, log, SimParameters(**params), lambda: 0.0), out, log


def test_teams_are_laid_out_side_by_side(pushing):
    sim = Simulation(pushing)
    names = ["robot_0", "robot_1", "robot_2"]
    assert Team.of(0, 1, "payload", names, 3.0, sim).namespace == ""
    team = Team.of(1, 2, "payload", names, 3.0, sim)
    assert (team.namespace, team.payload_name, team.origin_y_m) == ("/team_1", "payload_1", 3.0)
    assert team.robot_names == ["robot_3", "robot_4", "robot_5"]
    assert team.hold.num_agents == 3 and team.hold.stale_after_s == 0.5


def test_an_episode_starts_on_the_next_period_with_step_0_out(pushing):
    stepper, out, _ = _stepper(pushing)
    start = stepper.next_start_s()
    assert start == pytest.approx(pushing.timing.control_period_s)
    stepper.begin(seed=7, episode=0, start_s=start, now_s=100.0)
    assert out.events == [("clock", start), ("poses", start, 0), ("step", 0, False)]
    assert stepper.waiting_since == stepper.last_sent_s == 100.0


def test_lockstep_advances_once_every_agent_answered(pushing):
    stepper, out, _ = _stepper(pushing)
    stepper.begin(7, 0, stepper.next_start_s(), now_s=0.0)
    team = stepper.teams[0]
    out.events.clear()
    for agent in range(2):
        stepper.on_agent_step(team, 0, 0, agent, [0.1, 0.0], now_s=0.1)
    assert out.events == [] and team.sim.step == 0
    stepper.on_agent_step(team, 0, 0, 2, [0.1, 0.0], now_s=0.2)
    assert team.sim.step == 1 and out.events[-1] == ("step", 1, False)
    poses = [e for e in out.events if e[0] == "poses"]
    assert len(poses) == round(pushing.timing.control_period_s * 120.0)  # the mocap grid


def test_a_command_arrives_on_the_simulation_clock(pushing):
    clock = [10.0]
    sims = [Simulation(pushing)]
    teams = [Team.of(0, 1, "payload", ["robot_0", "robot_1", "robot_2"], 3.0, sims[0])]
    stepper = Stepper(teams, Out(), Log(), SimParameters(speed=2.0), lambda: clock[0])
    stepper.publish_time(5.0)
    assert stepper.arrival_s(now_s=10.5) == pytest.approx(6.0)  # 0.5 s of wall at 2x


def test_the_watchdog_resends_then_declares_silent_agents_lost(pushing):
    stepper, out, log = _stepper(pushing, resend_after_s=0.2, lockstep_timeout_s=1.0)
    stepper.begin(7, 0, stepper.next_start_s(), now_s=0.0)
    team = stepper.teams[0]
    out.events.clear()
    stepper.watchdog(now_s=0.1)
    assert out.events == []
    stepper.watchdog(now_s=0.3)
    assert out.events == [("step", 0, True)]  # re-sent, not advanced
    stepper.watchdog(now_s=1.5)  # no broadcast from the server: nobody is to blame
    assert team.sim.step == 0 and "no broadcast from its server" in log.lines[-1][1]
    team.broadcast = (0, 0)
    stepper.watchdog(now_s=1.6)
    assert log.lines[-1][0] == "error" and "[0, 1, 2]" in log.lines[-1][1]
    assert team.sim.step == 1  # their robots stop; the episode goes on


def _server(config, **params):
    logic = ObservationServer(config, BODIES)
    diagnostics, log = Diagnostics(3), Log()
    cycle = FreezeCycle(logic, ServerParameters(**params), diagnostics, log)
    return logic, cycle, diagnostics, log


def _tick(episode, step, stamp_s=0.0):
    sec = int(stamp_s)
    stamp = SimpleNamespace(sec=sec, nanosec=round((stamp_s - sec) * 1e9))
    return SimpleNamespace(episode=episode, step=step, header=SimpleNamespace(stamp=stamp))


def test_a_new_tick_waits_and_a_next_one_counts_the_skipped_step(pushing):
    logic, cycle, diagnostics, log = _server(pushing, snapshot_timeout_s=0.5)
    logic.reset(0, 0)
    assert cycle.on_tick(_tick(0, 0, 1.0), now_s=10.0) is True
    assert cycle.due(now_s=10.1) is None  # no pose yet, timeout not reached
    assert cycle.on_tick(_tick(0, 0, 1.0), now_s=10.2) is None  # the same step again
    assert cycle.on_tick(_tick(0, 1, 1.25), now_s=10.3) is True
    assert diagnostics.skipped_steps == 1 and "step 0 skipped" in log.lines[-1][1]
    tick, ready, waited_s = cycle.due(now_s=10.9)
    assert (tick.step, ready, waited_s) == (1, False, pytest.approx(0.6))
    assert cycle.trigger.tick is None


def test_the_timer_trigger_freezes_at_once_and_a_broadcast_is_resent(pushing):
    logic, cycle, _, _ = _server(pushing, snapshot_trigger="timer", resend_after_s=0.2)
    logic.reset(0, 0)
    cycle.trigger.arm(_tick(0, 0), now_s=0.0)
    assert cycle.due(now_s=0.0)[1] is True
    broadcast = SimpleNamespace(episode=0, step=0)
    cycle.sent(broadcast, now_s=1.0)
    assert cycle.resend(now_s=1.1) is None
    assert cycle.resend(now_s=1.3) is broadcast
    assert cycle.resend(now_s=1.4) is None  # counted from the re-send
    cycle.reset()
    assert cycle.resend(now_s=5.0) is None and cycle.applied_stamp == [None] * 3


def test_the_timer_episode_runs_its_steps_and_survives_a_restart(pushing, tmp_path):
    logic = ObservationServer(pushing, BODIES)
    state_file = str(tmp_path / "server.state.json")
    keeper = EpisodeKeeper(logic, pushing, state_file, Log())
    assert keeper.next_timer_step(now_s=0.0) is None  # no episode yet
    keeper.reset(3, 11, timer=True)
    assert [keeper.next_timer_step(now_s=50.0 + k) for k in range(3)] == [0, 1, 2]
    assert keeper.writer.flush()  # written in the background (StateWriter)
    assert ServerState.load(state_file).started_s == 50.0
    period = pushing.timing.control_period_s
    restarted = EpisodeKeeper(ObservationServer(pushing, BODIES), pushing, state_file, Log())
    now_s = 50.0 + 10.5 * period
    restarted.resume_timer_episode(now_s=now_s)
    expected = ServerState.load(state_file).step_at(now_s, period)
    assert restarted.timer_step == expected in (10, 11) and restarted.was_reset
    keeper.timer_step = pushing.timing.episode_steps
    assert keeper.next_timer_step(now_s=99.0) is None and keeper.timer_step is None


def test_diagnostics_warn_while_rejections_grow(pushing):
    logic = ObservationServer(pushing, BODIES)
    diagnostics = Diagnostics(3)
    rows = diagnostics.rows(logic, ["robot_0", "robot_1", "robot_2"])
    assert len(rows) == 4 + 3 + 1 and not any(r.warn for r in rows)
    assert logic.on_pose("robot_1", 1.0, float("nan"), 0.0, 0.0) is not None
    grown = {r.name: r for r in diagnostics.rows(logic, ["robot_0", "robot_1", "robot_2"])}
    assert grown["et_server: mocap robot_1"].warn
    again = {r.name: r for r in diagnostics.rows(logic, ["robot_0", "robot_1", "robot_2"])}
    assert not again["et_server: mocap robot_1"].warn  # reported once
    diagnostics.skipped_steps = 2
    last = diagnostics.rows(logic, ["robot_0", "robot_1", "robot_2"])[-1]
    assert last.warn and last.values == [("skipped steps", "2")]


def test_an_agent_decides_without_an_answer_and_keeps_its_own_fields(pushing):
    from et_agent.agent_logic import AgentLogic
    from et_agent.stepping import StepDecider
    from et_core.runtime import load_runtime

    policy = load_runtime("policies/pushing-event")
    logic = AgentLogic(1, pushing, policy, policy.layout)
    decider = StepDecider(logic, 3, policy.layout)
    decoded = decider.decode(None)
    assert decoded.own is None and decoded.error is None
    width = len(ObservationServer(pushing, BODIES).builder.broadcast_labels)
    decision = decider.decide(np.zeros(width), decoded)
    assert decision.u.shape == (2,)


def test_the_state_writer_keeps_the_newest_state_and_writes_it_whole(tmp_path):
    """The server's state file is written in the background (a charge does not wait for the
    disk); the newest submitted state is the file's content, never half a file."""
    import json

    from et_server.server_logic import StateWriter

    path = tmp_path / "state.json"
    writer = StateWriter(str(path))
    for k in range(200):
        writer.submit(json.dumps({"episode": 0, "k": k, "pad": "x" * 1000}))
    assert writer.flush()
    assert json.loads(path.read_text())["k"] == 199
    assert not (tmp_path / "state.json.tmp").exists()
