"""The observation server's logic, free of ROS: poses in, snapshots and field answers out.

It keeps one :class:`et_core.mocap.PoseTrack` per body, estimates velocities from the poses,
freezes a snapshot per control step (broadcast b and every robot's fields, via the task's
snapshot builder from the registry: the batched simulator's own formulas), answers field requests with exactly the requested values, and counts the
communication cost of eq. (10). Time is always passed in (seconds of the node clock).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from et_core.config import TaskConfig
from et_core.layout import MASKED_VALUE
from et_core.mocap import PoseRejected, PoseTrack
from et_core.tasks import make_snapshot_builder
from et_core.tasks.graph import BodyEstimate


@dataclass
class Snapshot:
    """What the server froze for one control step."""

    episode: int
    step: int
    stamp_s: float
    broadcast: np.ndarray
    """``(len(b),)``."""
    fields: np.ndarray
    """``(N, D)`` every robot's fields."""
    stale_bodies: list[str]
    """Bodies whose newest pose was older than the staleness limit at freeze time."""


@dataclass
class FieldAnswer:
    """The answer to one request (mirrors ``et_interfaces/srv/RequestFields``)."""

    accepted: bool
    error: str
    step: int
    stamp_s: float
    values: np.ndarray
    """``(N * D,)``, -1 wherever not delivered."""
    received: np.ndarray
    """``(N * L,)`` bool."""
    own_values: np.ndarray
    """``(D,)`` the requester's own fields (free)."""
    fields_returned: int


@dataclass
class CostLedger:
    """Communication cost of the running episode, eq. (10)."""

    episode_cost: int = 0
    step_costs: dict[int, int] = field(default_factory=dict)

    def add(self, step: int, fields: int) -> None:
        self.episode_cost += fields
        self.step_costs[step] = self.step_costs.get(step, 0) + fields

    def to_dict(self) -> dict:
        return {"episode_cost": self.episode_cost, "step_costs": self.step_costs}

    @classmethod
    def from_dict(cls, data: dict) -> CostLedger:
        steps = {int(k): int(v) for k, v in data["step_costs"].items()}
        return cls(int(data["episode_cost"]), steps)


class ObservationServer:
    """Aggregates mocap poses and serves event-triggered field requests."""

    def __init__(
        self,
        config: TaskConfig,
        body_names: list[str],
        velocity_window: int = 2,
        stale_after_s: float = 0.5,
        requests_per_step: int = 4,
    ) -> None:
        """``requests_per_step``: rejected requests per agent service and control step that are
        still published as events (an agent sends one request a step); the rest are counted."""
        self.config = config
        self.num_agents = config.num_agents
        if len(body_names) != self.num_agents + 1:
            raise ValueError(
                f"need {self.num_agents + 1} body names (payload first), got {body_names}"
            )
        self.body_names = list(body_names)
        self.tracks = {
            name: PoseTrack(window=velocity_window, limits=config.mocap) for name in body_names
        }
        self.builder = make_snapshot_builder(config)
        self.layout = self.builder.layout
        self.applied_input = np.zeros((self.num_agents, 2))
        self.stale_after_s = stale_after_s
        self.snapshot: Snapshot | None = None
        self.episode = 0
        self.seed: int | None = None
        """The running episode's seed (None: not told, e.g. robot mode's timer episodes)."""
        self.ledger = CostLedger()
        self.rejections: dict[tuple[str, str], int] = {}
        """``(body, reason) -> count`` of rejected pose samples (reasons: REJECTION_REASONS)."""
        self._last_logged: dict[tuple[str, str], float] = {}
        self.last_rejection: tuple[str, str] | None = None
        """``(body, reason)`` of the latest rejected pose."""
        self.answered: set[tuple[int, int]] = set()
        self.requests_per_step = requests_per_step
        self._step_rejections: dict[int, int] = {}
        self._budget_step: int | None = None
        self.rejected_requests = [0] * self.num_agents
        """Per endpoint (agent service): every rejected request."""
        self.rate_limited = [0] * self.num_agents
        """Per endpoint: rejected requests beyond the per-step budget (answered, not published)."""

    # ---- inputs ---------------------------------------------------------------------------
    def reset(self, episode: int, seed: int | None = None) -> None:
        """New episode (``seed``: its seed, which decides the goal where the task draws one):
        forget poses, snapshot and costs."""
        self.episode, self.seed = episode, seed
        self.builder.reset(seed)
        for track in self.tracks.values():
            track.clear()
        self.applied_input[:] = 0.0
        self.snapshot = None
        self.ledger = CostLedger()
        self.answered.clear()

    def on_pose(
        self,
        body: str,
        stamp_s: float,
        x: float,
        y: float,
        yaw: float,
        now_s: float | None = None,
        quaternion_norm: float = 1.0,
    ) -> str | None:
        """Record a pose; returns an error text (and keeps the old pose) if it is unusable.

        ``now_s``: the receiver's clock on the stamps' time base, for the future-stamp check."""
        track = self.tracks.get(body)
        if track is None:
            return f"unknown body '{body}'"
        try:
            track.add(stamp_s, x, y, yaw, now_s=now_s, quaternion_norm=quaternion_norm)
        except PoseRejected as error:
            key = self.last_rejection = (body, error.reason)
            self.rejections[key] = self.rejections.get(key, 0) + 1
            return f"pose of '{body}' rejected ({error.reason}, {self.rejections[key]} so far): {error}"
        return None

    @property
    def rejected_poses(self) -> int:
        """Every rejected pose sample so far."""
        return sum(self.rejections.values())

    def log_due(self, key: tuple[str, str], now_s: float, every_s: float = 1.0) -> bool:
        """Throttle per ``(body, reason)``: log its first rejection, then one per ``every_s``
        (each line carries the running count, so nothing is hidden)."""
        last = self._last_logged.get(key)
        if last is not None and now_s - last < every_s:
            return False
        self._last_logged[key] = now_s
        return True

    def on_applied_input(self, robot: int, u_v: float, u_omega: float) -> str | None:
        if not 0 <= robot < self.num_agents:
            return f"unknown robot index {robot}"
        if not (math.isfinite(u_v) and math.isfinite(u_omega)):
            return f"non-finite input of robot {robot}: ({u_v}, {u_omega})"
        self.applied_input[robot] = (u_v, u_omega)
        return None

    def poses_ready(self, stamp_s: float) -> bool:
        """Every body has a pose stamped at or after ``stamp_s`` (minus half a microsecond)."""
        return all(arrived(track.last_stamp, stamp_s) for track in self.tracks.values())

    # ---- snapshot -------------------------------------------------------------------------
    def freeze(self, step: int, stamp_s: float) -> Snapshot:
        """Freeze the world estimate for control step ``step`` at time ``stamp_s``."""
        stale = []
        estimates = []
        for name in self.body_names:
            track = self.tracks[name]
            if track.last_stamp is None:
                raise ValueError(f"no pose of '{name}' received yet")
            if stamp_s - track.last_stamp > self.stale_after_s:
                stale.append(name)
            estimates.append(BodyEstimate.of(track.estimate()))
        broadcast, fields = self.builder.build(estimates, self.applied_input.copy())
        self.snapshot = Snapshot(self.episode, step, stamp_s, broadcast, fields, stale)
        return self.snapshot

    # ---- requests -------------------------------------------------------------------------
    def _reject(self, message: str, step: int = 0, stamp_s: float = 0.0) -> FieldAnswer:
        d, n, num_fields = self.layout.num_dims, self.num_agents, self.layout.num_fields
        return FieldAnswer(
            False,
            message,
            step,
            stamp_s,
            np.full(n * d, MASKED_VALUE),
            np.zeros(n * num_fields, dtype=bool),
            np.full(d, MASKED_VALUE),
            0,
        )

    def count_rejection(self, endpoint: int) -> bool:
        """Count a request rejected on ``endpoint``'s service; True while the endpoint has had
        at most ``requests_per_step`` rejections this snapshot step (publish it as an event),
        False beyond (counted as rate limited; the node drops it unanswered, since answering
        a flood costs the CPU the other agents' answers need). Valid requests are always
        served, so a flood of bad requests on one service neither starves its agent nor floods
        the events, the log or the recording."""
        self.rejected_requests[endpoint] += 1
        step = None if self.snapshot is None else self.snapshot.step
        if step != self._budget_step:
            self._budget_step, self._step_rejections = step, {}
        used = self._step_rejections.get(endpoint, 0) + 1
        self._step_rejections[endpoint] = used
        if used > self.requests_per_step:
            self.rate_limited[endpoint] += 1
            return False
        return True

    def handle_request(
        self, requester: int, step: int, agent_mask, field_mask, endpoint: int | None = None
    ) -> FieldAnswer:
        """Serve exactly the requested (agent, field) values of the current snapshot.

        ``endpoint``: the agent whose own request service took the request (the identity comes
        from the endpoint, not the message): a request claiming another ``requester`` is refused
        and not charged."""
        n, num_fields, _d = self.num_agents, self.layout.num_fields, self.layout.num_dims
        snap = self.snapshot
        if snap is None:
            return self._reject("no snapshot yet (episode not started)")
        if not 0 <= requester < n:
            return self._reject(
                f"unknown requester id {requester} (agents are 0..{n - 1})", snap.step, snap.stamp_s
            )
        if endpoint is not None and requester != endpoint:
            return self._reject(
                f"requester id {requester} on agent {endpoint}'s request service: an agent "
                "requests only as itself",
                snap.step,
                snap.stamp_s,
            )
        if len(agent_mask) != n:
            return self._reject(
                f"agent_mask has length {len(agent_mask)}, expected N = {n}",
                snap.step,
                snap.stamp_s,
            )
        if len(field_mask) != num_fields:
            return self._reject(
                f"field_mask has length {len(field_mask)}, expected L = {num_fields}",
                snap.step,
                snap.stamp_s,
            )
        if step != snap.step:
            return self._reject(
                f"request for step {step}, the snapshot is step {snap.step}",
                snap.step,
                snap.stamp_s,
            )
        if (requester, step) in self.answered:
            return self._reject(
                f"agent {requester} already requested step {step}", snap.step, snap.stamp_s
            )
        self.answered.add((requester, step))
        w = np.asarray(agent_mask, dtype=bool)
        z = np.asarray(field_mask, dtype=bool)
        stale_agents = {
            self.body_names.index(b) - 1 for b in snap.stale_bodies if b != self.body_names[0]
        }
        for agent in stale_agents:
            w[agent] = False  # a stale robot's data is not delivered (and not charged)
        received = w[:, None] & z[None, :]
        dim_mask = received[:, list(self.layout.dim_index())]
        values = np.where(dim_mask, snap.fields, MASKED_VALUE).reshape(-1)
        fields_returned = int(received.sum())
        self.ledger.add(step, fields_returned)
        error = ""
        if stale_agents & set(np.flatnonzero(np.asarray(agent_mask, dtype=bool)).tolist()):
            error = f"stale pose: fields of agents {sorted(stale_agents)} not delivered"
        return FieldAnswer(
            True,
            error,
            snap.step,
            snap.stamp_s,
            values,
            received.reshape(-1),
            snap.fields[requester].copy(),
            fields_returned,
        )


# ---- the step protocol around the server -------------------------------------------------
class TickKind(Enum):
    """What a simulator tick is to the server (:meth:`FreezeTrigger.classify`)."""

    OTHER_EPISODE = "other episode"
    """Not the running episode: ignored."""
    FROZEN = "frozen"
    """A re-sent tick of the step already frozen: pass its broadcast on again."""
    PENDING = "pending"
    """The step waiting to be frozen: nothing to do."""
    NEW = "new"
    """A new step: wait for its poses and inputs, then freeze it."""


def not_ready(
    server: ObservationServer, applied_stamps: list[float | None], stamp_s: float
) -> list[str]:
    """What a snapshot at ``stamp_s`` still waits for: ``pose of <body>`` for every body
    without a pose stamped at or after it, ``input of robot <i>`` for every robot whose applied
    input up to it has not arrived (empty: ready)."""
    poses = [
        f"pose of {body}"
        for body, track in server.tracks.items()
        if not arrived(track.last_stamp, stamp_s)
    ]
    inputs = [
        f"input of robot {i}" for i, s in enumerate(applied_stamps) if not arrived(s, stamp_s)
    ]
    return poses + inputs


def arrived(stamp: float | None, stamp_s: float) -> bool:
    """A sample stamped ``stamp`` [s] (None: none yet) is at or after ``stamp_s``, with 0.5 us
    of slack for the stamps' nanosecond rounding."""
    return stamp is not None and stamp >= stamp_s - 5e-7


def inputs_ready(applied_stamps: list[float | None], stamp_s: float) -> bool:
    """Every robot's applied input up to the step's time ``stamp_s`` has arrived (stamps in
    seconds)."""
    return all(arrived(s, stamp_s) for s in applied_stamps)


class FreezeTrigger:
    """When control step k's snapshot is frozen: once its poses and applied inputs are in, or
    after ``timeout_s`` of steady time without them (then stale bodies are reported)."""

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self.tick: Any = None
        """The pending step's tick (the node's message; None: nothing to freeze)."""
        self.since_s = 0.0
        """Steady time the pending tick arrived [s]."""

    def classify(self, server: ObservationServer, episode: int, step: int) -> TickKind:
        if episode != server.episode:
            return TickKind.OTHER_EPISODE
        snap = server.snapshot
        if snap is not None and snap.step == step:
            return TickKind.FROZEN
        if self.tick is not None and self.tick.step == step:
            return TickKind.PENDING
        return TickKind.NEW

    def arm(self, tick: Any, now_s: float) -> None:
        """Wait for ``tick``'s step (it has ``.step``) from ``now_s`` on."""
        self.tick, self.since_s = tick, now_s

    def clear(self) -> None:
        self.tick = None

    def waited_s(self, now_s: float) -> float:
        return now_s - self.since_s

    def due(self, now_s: float, ready: bool) -> bool:
        """Freeze now: the step's data is ``ready``, or the timeout ran out."""
        return self.tick is not None and (ready or self.waited_s(now_s) >= self.timeout_s)


def resend_due(
    server: ObservationServer, step: int, now_s: float, sent_s: float, resend_after_s: float
) -> bool:
    """Re-send step ``step``'s broadcast: some agent has not asked for it ``resend_after_s``
    after it was last sent (a late-matched subscription or a lost message must not cost an
    agent its step)."""
    asked = {agent for agent, answered_step in server.answered if answered_step == step}
    return len(asked) < server.config.num_agents and now_s - sent_s > resend_after_s


@dataclass
class ServerState:
    """What a restarted server needs to resume its episode: the episode, its cost ledger, the
    goal (None: the task's) and each body's newest poses (the velocity estimate's history)."""

    episode: int
    ledger: CostLedger
    goal_m: tuple[float, float] | None = None
    started_s: float | None = None
    """Timer trigger (robot mode): the node clock's time [s] the episode's step 0 was frozen
    at, so that a restarted server takes up the step the team is at; None in lockstep (the
    simulator's tick says the step)."""
    poses: dict[str, list[tuple[float, float, float, float]]] = field(default_factory=dict)
    """Per body, the samples ``(stamp_s, x_m, y_m, yaw_rad)`` its velocity estimate used at the
    last save (oldest first). Without them a restarted server's first snapshot would say every
    body stands still: in lockstep it gets only the step's re-sent pose before it freezes."""
    seed: int | None = None
    """The episode's seed (None: not known)."""

    @classmethod
    def of(cls, server: ObservationServer, started_s: float | None = None) -> ServerState:
        poses = {name: track.history() for name, track in server.tracks.items()}
        return cls(
            server.episode, server.ledger, server.builder.goal_m, started_s, poses, server.seed
        )

    def step_at(self, now_s: float, period_s: float) -> int:
        """The control step a timer-driven episode is at ``now_s`` (the next to freeze)."""
        if self.started_s is None:
            raise ValueError("no timer episode in this state")
        return int((now_s - self.started_s) // period_s) + 1

    def save(self, path: str) -> None:
        """Written atomically (a temporary file renamed): a crash never leaves half a file."""
        write_atomically(path, self.to_json())

    def to_json(self) -> str:
        """The state as the file holds it."""
        state = {
            "episode": self.episode,
            "ledger": self.ledger.to_dict(),
            "goal_m": self.goal_m,
            "started_s": self.started_s,
            "poses": {name: [list(sample) for sample in s] for name, s in self.poses.items()},
            "seed": self.seed,
        }
        return json.dumps(state)

    @classmethod
    def load(cls, path: str) -> ServerState:
        """The state in ``path``; ValueError (naming the file) when it cannot be read."""
        try:
            with open(path) as stream:
                state = json.load(stream)
            goal, started, seed = state.get("goal_m"), state.get("started_s"), state.get("seed")
            poses = {
                str(name): [_pose_sample(sample) for sample in samples]
                for name, samples in state.get("poses", {}).items()
            }
            return cls(
                int(state["episode"]),
                CostLedger.from_dict(state["ledger"]),
                None if goal is None else (float(goal[0]), float(goal[1])),
                None if started is None else float(started),
                poses,
                None if seed is None else int(seed),
            )
        except (OSError, ValueError, KeyError, TypeError, IndexError, AttributeError) as error:
            raise ValueError(f"cannot resume from {path}: {error}") from error

    def restore(self, server: ObservationServer) -> None:
        """Resume this episode on ``server`` (reset to it, with the ledger, goal and pose
        history). Poses the server received before it knew the episode are kept, after the
        saved ones they follow; a saved sample its track now rejects is left out."""
        held = {name: track.history() for name, track in server.tracks.items()}
        server.reset(self.episode, self.seed)
        server.ledger = self.ledger
        if self.goal_m is not None:
            server.builder.set_goal(*self.goal_m)
        for name, track in server.tracks.items():
            saved = self.poses.get(name, [])
            newest_saved = saved[-1][0] if saved else -math.inf
            for sample in [*saved, *(s for s in held[name] if s[0] > newest_saved)]:
                try:
                    track.add(*sample)
                except PoseRejected:
                    continue


def write_atomically(path: str, text: str) -> None:
    """``text`` into ``path`` through a temporary file renamed over it."""
    tmp = f"{path}.tmp"
    with open(tmp, "w") as stream:
        stream.write(text)
    os.replace(tmp, path)


class StateWriter:
    """Writes the newest server state in a background thread, so that a charge costs the
    request callback the state's serialisation only (tens of microseconds), not the file's
    open, write and rename: written at every charge, those took 41% of the server's time in a
    lockstep transport-high run (4 charges per 0.1 s step) and spaced its four answers ~12 ms
    apart (py-spy, 2026-12-21). Writes are coalesced: the newest state wins. A crash loses at
    most the state not yet written (the ms since the last charge)."""

    def __init__(self, path: str) -> None:
        import threading

        self.path = path
        self._pending: str | None = None
        self._busy = False
        self._wake = threading.Condition()
        self._thread = threading.Thread(target=self._run, name="state-writer", daemon=True)
        self._thread.start()

    def submit(self, text: str) -> None:
        """Write ``text`` soon (replacing any not yet written)."""
        with self._wake:
            self._pending = text
            self._wake.notify()

    def flush(self, timeout_s: float = 2.0) -> bool:
        """Wait until everything submitted is on disk; False after ``timeout_s``."""
        with self._wake:
            return self._wake.wait_for(
                lambda: self._pending is None and not self._busy, timeout=timeout_s
            )

    def _run(self) -> None:
        while True:
            with self._wake:
                self._wake.wait_for(lambda: self._pending is not None)
                text, self._pending, self._busy = self._pending, None, True
            try:
                write_atomically(self.path, text)
            except OSError:
                pass  # the next state tries again; a restart then resumes from an older one
            finally:
                with self._wake:
                    self._busy = False
                    self._wake.notify_all()


def _pose_sample(sample: Any) -> tuple[float, float, float, float]:
    """A saved ``[stamp_s, x_m, y_m, yaw_rad]``; ValueError unless four finite numbers."""
    values = tuple(float(v) for v in sample)
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"pose sample {sample!r} is not four finite numbers")
    return values  # type: ignore[return-value]
