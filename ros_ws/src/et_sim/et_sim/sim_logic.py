"""The simulator node's logic, free of ROS: episodes, commands, failure and mocap samples,
for any task: its world comes from the task registry (:func:`et_core.tasks.make_world`).

Time is passed in and kept as simulation seconds. An episode starts at ``start_s`` and its
control step k begins at ``start_s + k * control_period``. Dynamics advance one substep at a
time; mocap samples between substeps are interpolated linearly, which is exact for the
semi-implicit Euler integrator (a body moves at its new velocity throughout a substep).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from et_core.config import TaskConfig
from et_core.tasks import make_world


@dataclass
class EpisodeOutcome:
    """Ground-truth result of a finished episode."""

    episode: int
    seed: int
    steps: int
    success: bool
    final_distance_m: float
    performance: float
    lost_agents: list[int] = field(default_factory=list)


class Simulation:
    """Episodes of a task on its world (:class:`et_core.tasks.graph.TaskWorld`)."""

    def __init__(
        self,
        config: TaskConfig,
        contact_model: str = "spring",
        failure_enabled: bool | None = None,
    ) -> None:
        self.config = config
        self.world = make_world(config, contact_model=contact_model)
        self.period = config.timing.control_period_s
        self.substeps = config.timing.substeps
        self.dt = config.timing.dynamics_dt_s
        self.failure_enabled = True if failure_enabled is None else failure_enabled
        """False: no robot ever fails (the node's ``failure:=disabled``); otherwise the world
        draws the task's failure from the episode's seed, as the batched simulator does."""
        self.goal_override: tuple[float, float] | None = None
        """A goal set by the operator (``SetGoal``): every following episode's, instead of the
        task's (or the episode's draw)."""
        self._u_low, self._u_high = self.world.control_bounds()
        self.active = False
        self.episode = 0
        self.seed = 0
        self.start_s = 0.0
        self.step = 0
        self.substep = 0
        self.performance = 0.0
        self.lost: set[int] = set()
        self._before = self._after = None

    # ---- episodes -------------------------------------------------------------------------
    @property
    def failure_step(self) -> int | None:
        """First control step of this episode's failure (None: no robot fails)."""
        failure = self.world.failure() if self.active and self.failure_enabled else None
        return None if failure is None else failure[1]

    @property
    def failed_robot(self) -> int | None:
        """The robot whose actuator fails this episode (None: none)."""
        failure = self.world.failure() if self.active and self.failure_enabled else None
        return None if failure is None else failure[0]

    def set_goal(self, goal_m: tuple[float, float]) -> None:
        """The operator's goal, from now on (this episode and the following)."""
        self.goal_override = goal_m
        self.world.goal_m = goal_m

    def reset(self, seed: int, episode: int, start_s: float) -> None:
        self.world.reset(seed)
        if self.goal_override is not None:
            self.world.goal_m = self.goal_override
        self.seed, self.episode, self.start_s = seed, episode, start_s
        self.step = self.substep = 0
        self.performance = 0.0
        self.lost = set()
        self.active = True
        poses = self.world.poses()
        self._before = self._after = (start_s, poses)

    def is_running(self, episode: int, seed: int) -> bool:
        """Episode ``episode`` with ``seed`` has started and not yet ended: a reset to it is a
        repeated request, not a restart."""
        return self.active and not self.done and (self.episode, self.seed) == (episode, seed)

    @property
    def steps_per_episode(self) -> int:
        return self.config.timing.episode_steps

    def step_time(self, step: int) -> float:
        return self.start_s + step * self.period

    @property
    def now_s(self) -> float:
        """Simulation time of the integrated state."""
        return self.start_s + (self.step * self.substeps + self.substep) * self.dt

    @property
    def done(self) -> bool:
        return self.step >= self.steps_per_episode

    # ---- dynamics -------------------------------------------------------------------------
    def applied_inputs(self, commands: np.ndarray) -> np.ndarray:
        """What the robots apply: commands clamped to the bounds, zero for the failed robot
        (from the failure step on) and for robots whose agent is lost."""
        u = np.array(commands, dtype=np.float64).reshape(self.config.num_agents, 2)
        u = np.where(np.isfinite(u), u, 0.0)
        u = np.clip(u, self._u_low, self._u_high)
        if self.failure_step is not None and self.step >= self.failure_step:
            u[self.failed_robot] = 0.0
        for agent in self.lost:
            u[agent] = 0.0
        return u

    def advance_substep(self, commands: np.ndarray) -> bool:
        """Integrate one substep; returns True when this completed a control step."""
        if not self.active:
            raise RuntimeError("no running episode")
        self._before = (self.now_s, self.world.poses())
        self.world.step(self.applied_inputs(commands))
        self.substep += 1
        completed = self.substep == self.substeps
        if completed:
            self.substep = 0
            self.step += 1
            self.performance -= self.world.distance_to_goal()
        self._after = (self.now_s, self.world.poses())
        return completed

    def poses_at(self, t: float) -> dict[str, tuple[float, float, float]]:
        """Body poses at time ``t`` within the last substep (clamped to its ends)."""
        (t0, p0), (t1, p1) = self._before, self._after
        if t1 <= t0:
            return dict(p1)
        a = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
        return {
            name: tuple(v0 + a * (v1 - v0) for v0, v1 in zip(p0[name], p1[name])) for name in p1
        }

    def outcome(self) -> EpisodeOutcome:
        distance = self.world.distance_to_goal()
        return EpisodeOutcome(
            episode=self.episode,
            seed=self.seed,
            steps=self.step,
            success=distance <= self.config.success_radius_m,
            final_distance_m=distance,
            performance=self.performance,
            lost_agents=sorted(self.lost),
        )


def mocap_stamps(t_from: float, t_to: float, rate_hz: float, origin: float) -> list[float]:
    """Mocap sample times in ``(t_from, t_to]`` on the grid ``origin + k / rate_hz``."""
    first = math.floor((t_from - origin) * rate_hz + 1e-9) + 1
    last = math.floor((t_to - origin) * rate_hz + 1e-9)
    return [origin + k / rate_hz for k in range(first, last + 1)]


class PoseCorruptor:
    """Optional mocap noise and dropouts, from their own seeded generator."""

    def __init__(
        self, noise_m: float = 0.0, noise_rad: float = 0.0, dropout: float = 0.0, seed: int = 0
    ) -> None:
        self.noise_m, self.noise_rad, self.dropout = noise_m, noise_rad, dropout
        self.rng = np.random.default_rng(seed)

    def apply(self, pose: tuple[float, float, float]) -> tuple[float, float, float] | None:
        """The pose as the mocap reports it, or None when this sample is dropped."""
        if self.dropout > 0 and self.rng.random() < self.dropout:
            return None
        if self.noise_m == 0 and self.noise_rad == 0:
            return pose
        dx, dy = self.rng.normal(0.0, self.noise_m, size=2) if self.noise_m else (0.0, 0.0)
        dyaw = self.rng.normal(0.0, self.noise_rad) if self.noise_rad else 0.0
        return pose[0] + dx, pose[1] + dy, pose[2] + dyaw


# ---- lockstep and real-time command rules ------------------------------------------------
class AckOutcome(Enum):
    """What an agent's step answer did to the lockstep barrier (:meth:`LockstepBarrier.accept`)."""

    ACCEPTED = "accepted"
    BACK = "back"
    """Accepted from an agent that had been declared lost: its robot moves again."""
    LATE = "late"
    """An answer to another step (an earlier one): ignored."""
    MALFORMED = "malformed"
    """An agent index outside the team or a control of the wrong size: ignored."""


class LockstepBarrier:
    """One team's lockstep barrier: the control step advances once every live agent answered.

    An agent silent for the node's timeout is declared lost (:meth:`declare_lost`); its robot
    applies zero (the simulation's ``lost`` set) until it answers again."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        self.acks: dict[int, np.ndarray] = {}
        """Agent index -> its ``(2,)`` command for the current step."""

    def clear(self) -> None:
        """A new step: nobody has answered it."""
        self.acks = {}

    def accept(self, episode: int, step: int, agent: int, control) -> AckOutcome:
        """Agent ``agent``'s command for ``(episode, step)``."""
        sim = self.sim
        if episode != sim.episode or step != sim.step:
            return AckOutcome.LATE
        if not 0 <= agent < sim.config.num_agents or len(control) != 2:
            return AckOutcome.MALFORMED
        outcome = AckOutcome.BACK if agent in sim.lost else AckOutcome.ACCEPTED
        sim.lost.discard(agent)
        self.acks[agent] = np.asarray(control, dtype=float)
        return outcome

    def missing(self) -> set[int]:
        """Live agents that have not answered the current step."""
        return set(range(self.sim.config.num_agents)) - self.sim.lost - set(self.acks)

    def complete(self) -> bool:
        """Every live agent has answered."""
        return not self.missing()

    def declare_lost(self) -> set[int]:
        """The missing agents are lost (their robots stop); returns them."""
        missing = self.missing()
        self.sim.lost |= missing
        return missing

    def commands(self) -> np.ndarray:
        """``(N, 2)`` the answered commands, zero for the agents that did not answer."""
        u = np.zeros((self.sim.config.num_agents, 2))
        for agent, control in self.acks.items():
            u[agent] = control
        return u


class CommandHold:
    """Real time: each robot's commands as they arrived, each held until the next one (a
    zero-order hold, as a robot's driver holds its last command), or until it is
    ``stale_after_s`` old, after which the robot's own watchdog applies zero. Times are
    simulation seconds.

    The simulator integrates a dynamics step once the wall clock has passed its end, with the
    mean of the held commands over the step (:meth:`mean`): a command acts from when it
    arrived, for the share of the step after it (exact for force inputs: the same impulse).
    Integrating at the step's start with the command of that moment instead delayed every
    command to the next step: a whole control period for transport (one dynamics step per
    period), which made its force loop diverge (0 of 20 real-time episodes)."""

    def __init__(self, num_agents: int, stale_after_s: float) -> None:
        self.num_agents = num_agents
        self.stale_after_s = stale_after_s
        self.clear()

    def clear(self) -> None:
        """No command yet: every robot applies zero."""
        self.arrivals: list[list[tuple[float, np.ndarray]]] = [[] for _ in range(self.num_agents)]

    def set(self, robot: int, t_s: float, u) -> None:
        """Robot ``robot``'s command ``u (2,)`` arrived at ``t_s``."""
        history = self.arrivals[robot]
        if history and t_s < history[-1][0]:
            t_s = history[-1][0]  # the clock estimate went back a little: keep the order
        history.append((t_s, np.asarray(u, dtype=float)))

    def mean(self, t0_s: float, t1_s: float) -> np.ndarray:
        """``(N, 2)`` each robot's applied command averaged over ``[t0_s, t1_s]``; the history
        before ``t0_s`` is forgotten (but the command then in force)."""
        out = np.zeros((self.num_agents, 2))
        span = t1_s - t0_s
        for robot, history in enumerate(self.arrivals):
            while len(history) > 1 and history[1][0] <= t0_s:
                history.pop(0)
            total = np.zeros(2)
            for index, (start, u) in enumerate(history):
                end = history[index + 1][0] if index + 1 < len(history) else math.inf
                end = min(end, start + self.stale_after_s)
                overlap = min(end, t1_s) - max(start, t0_s)
                if overlap > 0:
                    total += u * overlap
            out[robot] = total / span if span > 0 else 0.0
        return out
