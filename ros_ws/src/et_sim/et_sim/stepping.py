"""How the simulator node steps its teams, free of ROS: lockstep's barrier and watchdog, real
time's tick, and the order in which poses, ``/clock`` and ticks go out.

The node (``et_sim.sim_node``) passes the steady-clock time ``now_s`` into every call and
publishes through a :class:`StepOutput`; what is published, and in which order, is what the
node published itself before this module existed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from et_sim.contract import SimParameters
from et_sim.sim_logic import (
    AckOutcome,
    CommandHold,
    LockstepBarrier,
    Simulation,
    mocap_stamps,
)

LOCKSTEP_POLL_S = 0.05
"""How often the lockstep watchdog looks for a re-send or a lost agent (steady clock) [s]."""


@dataclass
class Team:
    """One payload and its robots, simulated in their own frame; mocap poses are published
    shifted by ``origin_y_m`` so that several teams share one world without touching."""

    index: int
    namespace: str
    payload_name: str
    robot_names: list[str]
    origin_y_m: float
    sim: Simulation
    pose_pubs: dict = field(default_factory=dict)
    applied_pubs: list = field(default_factory=list)
    tick_pub: object = None
    result_pub: object = None
    hold: CommandHold | None = None
    """Real time: the robots' commands as they arrived (simulation seconds)."""
    barrier: LockstepBarrier | None = None
    broadcast: tuple[int, int] | None = None
    """``(episode, step)`` of the newest broadcast its server sent."""

    def __post_init__(self) -> None:
        self.barrier = LockstepBarrier(self.sim)
        # A robot's own watchdog stops it 0.5 s (simulation time) after its last command.
        self.hold = CommandHold(len(self.robot_names), stale_after_s=0.5)

    @classmethod
    def of(
        cls,
        index: int,
        teams: int,
        payload_name: str,
        robot_names: list[str],
        spacing_m: float,
        sim: Simulation,
    ) -> Team:
        """Team ``index`` of ``teams``: one team keeps the given names in the root
        namespace; several are ``/team_<t>`` with ``payload_<t>`` and robots ``N * t + i``."""
        n = len(robot_names)
        single = teams == 1
        return cls(
            index=index,
            namespace="" if single else f"/team_{index}",
            payload_name=payload_name if single else f"payload_{index}",
            robot_names=robot_names if single else [f"robot_{n * index + i}" for i in range(n)],
            origin_y_m=index * spacing_m,
            sim=sim,
        )


class StepOutput(Protocol):
    """Where a :class:`Stepper` publishes (the node's publishers)."""

    def poses(self, stamp: float, poses: dict[str, tuple[float, float, float]], team: Team) -> None:
        """Every body of ``team`` at simulation time ``stamp``."""

    def clock(self, stamp: float) -> None:
        """``/clock`` at ``stamp`` (if the node publishes it)."""

    def team_step(self, team: Team, resend: bool) -> None:
        """After ``team``'s control step: applied inputs, tick (and the episode result)."""


class Stepper:
    """The teams' shared clock: ``teams[0].sim`` is every team's time."""

    def __init__(
        self,
        teams: list[Team],
        out: StepOutput,
        log: Any,
        params: SimParameters,
        clock: Callable[[], float],
    ) -> None:
        """``log``: an rclpy logger (its throttled calls are per call site, here); ``clock``:
        the steady clock [s], read when the simulation time moves on (commands' arrivals are
        placed on the simulation clock from it)."""
        self.teams, self.out, self.log = teams, out, log
        self.sim = teams[0].sim
        self.mocap_rate_hz, self.speed = params.mocap_rate_hz, params.speed
        self.lockstep_timeout_s = params.lockstep_timeout_s
        self.resend_after_s = params.resend_after_s
        self.waiting_since: float | None = None
        self.last_sent_s = 0.0
        self.sim_time = 0.0
        self.clock = clock
        self.sim_time_steady_s = clock()
        """Steady-clock time [s] at which ``sim_time`` was reached."""
        self.anchor: tuple[float, float] | None = None
        """Real time: ``(simulation s, steady s)`` of the running episode's start, so the
        simulation follows the wall clock (times ``speed``) however late a tick fires."""
        self.streamed_s = -math.inf
        """Newest stamp published on the pose streams and /clock: both stay in stamp order."""

    # ---- publishing order -----------------------------------------------------------------
    def publish_time(self, stamp: float) -> None:
        self.sim_time, self.sim_time_steady_s = stamp, self.clock()
        if stamp >= self.streamed_s:
            self.out.clock(stamp)

    def stream_until(self, stamp: float) -> None:
        """Real time: publish every team's poses at the mocap-grid samples after the newest
        one streamed, up to ``stamp``, and at ``stamp`` itself, never going back in time (the
        server rejects an older sample)."""
        if stamp <= self.streamed_s:
            return
        sim = self.sim
        since = max(self.streamed_s, stamp - sim.period)
        grid = mocap_stamps(since, stamp, self.mocap_rate_hz, sim.start_s)
        for t in [*(g for g in grid if g < stamp - 1e-9), stamp]:
            for team in self.teams:
                self.out.poses(t, team.sim.poses_at(t), team)
        self.streamed_s = stamp

    def publish_step(self, now_s: float, resend: bool = False) -> None:
        """After control step k's poses: applied inputs, tick (or the episode result)."""
        for team in self.teams:
            self.out.team_step(team, resend)
            if not resend:
                team.barrier.clear()
        self.last_sent_s = now_s
        if not resend:
            self.waiting_since = now_s

    # ---- episodes -------------------------------------------------------------------------
    def next_start_s(self) -> float:
        """Where a new episode starts: the control-period boundary after the newest time."""
        period = self.sim.period
        return (math.floor(self.sim_time / period + 1e-9) + 1) * period

    def begin(self, seed: int, episode: int, start_s: float, now_s: float) -> None:
        """Start episode ``episode`` at ``start_s``: step 0's poses and tick go out."""
        for team in self.teams:
            # Team t plays seed + t, so that teams differ and team 0 is the single-team episode.
            team.sim.reset(seed + team.index, episode, start_s)
            team.hold.clear()
            team.sim.world.applied_input[:] = 0.0
        self.publish_time(start_s)
        for team in self.teams:
            self.out.poses(start_s, team.sim.world.poses(), team)
        self.streamed_s = start_s
        self.anchor = (start_s, now_s)
        self.publish_step(now_s)

    # ---- lockstep -------------------------------------------------------------------------
    def on_agent_step(
        self, team: Team, episode: int, step: int, agent: int, control, now_s: float
    ) -> None:
        sim = team.sim
        if not sim.active or sim.done:
            return
        outcome = team.barrier.accept(episode, step, agent, control)
        if outcome is AckOutcome.LATE:
            return  # a late answer to an earlier step
        if outcome is AckOutcome.MALFORMED:
            self.log.warning(f"ignoring malformed AgentStep from agent {agent}")
            return
        if outcome is AckOutcome.BACK:
            self.log.info(f"{team.namespace} agent {agent} is back")
        self.maybe_advance(now_s)

    def maybe_advance(self, now_s: float) -> None:
        if not self.sim.active or self.sim.done:
            return
        if all(team.barrier.complete() for team in self.teams):
            self.advance_control_period(now_s)

    def advance_control_period(self, now_s: float) -> None:
        commands = [team.barrier.commands() for team in self.teams]
        completed = False
        while not completed:
            t_before = self.sim.now_s
            for team, u in zip(self.teams, commands):
                completed = team.sim.advance_substep(u)
            for stamp in mocap_stamps(
                t_before, self.sim.now_s, self.mocap_rate_hz, self.sim.start_s
            ):
                for team in self.teams:
                    self.out.poses(stamp, team.sim.poses_at(stamp), team)
            self.publish_time(self.sim.now_s)
        self.publish_step(now_s)

    def watchdog(self, now_s: float) -> None:
        sim = self.sim
        if not sim.active or sim.done or self.waiting_since is None:
            return
        if now_s - self.last_sent_s > self.resend_after_s:
            # Re-send this step's poses and tick: a subscriber matched late or a lost message
            # must not stall the episode (the server ignores a step it already froze).
            self.publish_step(now_s, resend=True)
        if now_s - self.waiting_since < self.lockstep_timeout_s:
            return
        for team in self.teams:
            if team.broadcast != (team.sim.episode, team.sim.step):
                self.log.warning(
                    f"{team.namespace or 'team'} step {sim.step}: no broadcast from its server "
                    f"for {now_s - self.waiting_since:.1f} s; waiting",
                    throttle_duration_sec=5.0,
                )
                continue
            missing = team.barrier.declare_lost()
            if missing:
                self.log.error(
                    f"{team.namespace} no command from agents {sorted(missing)} for step "
                    f"{sim.step} within {self.lockstep_timeout_s} s: their robots stop"
                )
        self.maybe_advance(now_s)

    # ---- real time ------------------------------------------------------------------------
    def arrival_s(self, now_s: float) -> float:
        """A command arriving at steady time ``now_s``, on the simulation clock (the episode's
        anchor plus the wall time since, times ``speed``)."""
        if self.anchor is None:
            return self.sim_time + (now_s - self.sim_time_steady_s) * self.speed
        sim_s, steady_s = self.anchor
        return sim_s + (now_s - steady_s) * self.speed

    def realtime_tick(self) -> None:
        # In real time the world keeps running after the episode's T steps (as a real one
        # does); the episode result is published once, at step T. A dynamics step is
        # integrated once the clock has passed its end, with the commands as they arrived
        # during it (CommandHold), and its poses go out then.
        # The target is the wall clock's (a tick that fires late, on a loaded machine, catches
        # up instead of slowing the world down: counting one mocap period per tick ran it at
        # 0.66-0.89x real time here under load).
        sim = self.sim
        if not sim.active or self.anchor is None:
            return
        target = self.arrival_s(self.clock())
        while sim.now_s + sim.dt <= target + 1e-9:
            t0 = sim.now_s
            completed = False
            for team in self.teams:
                completed = team.sim.advance_substep(team.hold.mean(t0, t0 + sim.dt))
            # The server freezes step k once it has poses stamped t_k: they go out now, with
            # the grid samples of the dynamics step before them.
            self.stream_until(sim.now_s)
            self.publish_time(sim.now_s)
            if completed and sim.step <= sim.steps_per_episode:
                self.publish_step(self.clock())
        if target > self.sim_time:
            self.publish_time(target)
