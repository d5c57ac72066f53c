"""The peer-to-peer scenario's logic, free of ROS (issue 30): an agent that measures and serves
its own robot's fields, and asks its peers for theirs.

Beside the client-server scenario (one server holds every robot's fields), each agent here

- measures its own fields (:class:`OwnSnapshotter`): it tracks its robot's and the payload's
  mocap poses (:class:`et_core.mocap.PoseTrack`, the server's limits and velocity window) and
  its robot's applied input, and freezes its fields for control step k at the step's stamp
  t_k once its samples up to t_k are in (the server's readiness rule,
  :func:`et_server.server_logic.arrived`), or after a timeout -- with the task's snapshot
  builder (:meth:`et_core.tasks.graph.SnapshotBuilder.fields`, bit-identical to the server's
  row of that robot);
- serves them (:class:`PeerServer`): exactly the requested fields of the frozen step, charged
  to its own ledger as eq. (10) charges them; a request for a step it has not frozen yet is
  deferred (answered once frozen, or refused after ``defer_s``), a wrong step, an unknown
  requester, a malformed mask or a second request of one requester in one step is refused and
  costs nothing;
- collects what it asked for (:class:`PeerCollection`): one answer per selected peer, its own
  fields from its own snapshot (when it selected itself, ``w_ii z_il = 1``, that is charged
  too, without a network hop), merged into the :class:`et_agent.agent_logic.Answer` the
  client-server answer would have been; what did not come back counts as -1.

Time is always passed in (seconds of the steady clock), so everything here is unit-tested
without ROS (``tests/graph/test_peer_logic.py``).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from et_core.config import TaskConfig
from et_core.layout import MASKED_VALUE, FieldLayout
from et_core.mocap import PoseRejected, PoseTrack
from et_core.tasks import make_snapshot_builder
from et_core.tasks.graph import BodyEstimate
from et_server.server_logic import arrived

from et_agent.agent_logic import Answer
from et_agent.contract import SCENARIOS

PAYLOAD, ROBOT = "payload", "robot"
"""The two bodies a peer tracks."""

TRACK_HISTORY = 64
"""Samples a peer's track keeps: its fields are estimated at the step's stamp t_k from the
samples up to t_k (in real time, samples after t_k can be in before the broadcast is)."""

RAW_SAMPLES = 256
"""Raw samples kept per body to rebuild the tracks at an episode's start (more than a control
period's worth at any mocap rate used here)."""


@dataclass
class OwnSnapshot:
    """What a peer froze for one control step."""

    episode: int
    step: int
    stamp_s: float
    fields: np.ndarray | None
    """``(D,)`` its robot's fields (None: no pose of a body yet, nothing to deliver)."""
    stale: bool
    """Its robot's newest pose was older than the staleness limit at freeze time (its fields
    are then not delivered, as the server does not deliver a stale robot's)."""
    ready: bool
    """Every sample up to the step's stamp was in (False: frozen by the timeout)."""

    @property
    def key(self) -> tuple[int, int]:
        return (self.episode, self.step)


class OwnSnapshotter:
    """A peer's own measurement: its robot's and the payload's poses, its applied input, and
    the freeze of its fields at each step's stamp."""

    def __init__(
        self,
        config: TaskConfig,
        index: int,
        velocity_window: int = 2,
        stale_after_s: float = 0.5,
        timeout_s: float = 0.5,
    ) -> None:
        self.config, self.index = config, index
        self.builder = make_snapshot_builder(config)
        self.layout: FieldLayout = self.builder.layout
        self.velocity_window = velocity_window
        self.stale_after_s, self.timeout_s = stale_after_s, timeout_s
        self.period_s = config.timing.control_period_s
        self.tracks = {body: self._track() for body in (PAYLOAD, ROBOT)}
        self.raw: dict[str, deque] = {body: deque(maxlen=RAW_SAMPLES) for body in self.tracks}
        self.applied = np.zeros(2)
        self.applied_stamp: float | None = None
        self.episode: int | None = None
        """The episode the tracks hold (None: none yet)."""
        self.pending: tuple[int, int, float] | None = None
        """``(episode, step, stamp_s)`` waiting to be frozen."""
        self.pending_since_s = 0.0
        self.snapshot: OwnSnapshot | None = None
        self.rejected = 0

    def _track(self) -> PoseTrack:
        return PoseTrack(
            window=self.velocity_window, history=TRACK_HISTORY, limits=self.config.mocap
        )

    # ---- inputs ---------------------------------------------------------------------------
    def on_pose(
        self, body: str, stamp_s: float, x: float, y: float, yaw: float, quaternion_norm=1.0
    ) -> str | None:
        """Record a sample of ``body`` (``payload`` or ``robot``); an error text if rejected."""
        self.raw[body].append((stamp_s, x, y, yaw, quaternion_norm))
        try:
            self.tracks[body].add(stamp_s, x, y, yaw, quaternion_norm=quaternion_norm)
        except PoseRejected as error:
            self.rejected += 1
            return f"pose of {body} rejected ({error.reason}): {error}"
        return None

    def on_applied(self, stamp_s: float, u: tuple[float, float]) -> None:
        self.applied = np.asarray(u, dtype=float)
        self.applied_stamp = stamp_s

    # ---- the step ---------------------------------------------------------------------------
    def arm(self, episode: int, step: int, stamp_s: float, now_s: float) -> bool:
        """Step ``step`` of ``episode`` (stamped ``stamp_s``, the broadcast's) waits to be
        frozen from ``now_s`` on. False if it is frozen or armed already. A new episode
        restarts the tracks from the raw samples of its own time (stamps from its start
        ``stamp_s - step * period`` on), as the server's reset clears its tracks before the
        episode's first sample."""
        key = (episode, step)
        if self.snapshot is not None and self.snapshot.key == key:
            return False
        if self.pending is not None and self.pending[:2] == key:
            return False
        if episode != self.episode:
            self._restart(stamp_s - step * self.period_s)
            self.episode = episode
        self.pending, self.pending_since_s = (episode, step, stamp_s), now_s
        return True

    def _restart(self, start_s: float) -> None:
        for body in self.tracks:
            track = self.tracks[body] = self._track()
            for stamp_s, x, y, yaw, norm in self.raw[body]:
                if arrived(stamp_s, start_s):
                    try:
                        track.add(stamp_s, x, y, yaw, quaternion_norm=norm)
                    except PoseRejected:
                        continue

    def not_ready(self) -> list[str]:
        """What the pending step still waits for (empty: ready, or nothing pending)."""
        if self.pending is None:
            return []
        stamp_s = self.pending[2]
        waiting = [
            f"pose of {b}" for b, t in self.tracks.items() if not arrived(t.last_stamp, stamp_s)
        ]
        if not arrived(self.applied_stamp, stamp_s):
            waiting.append("applied input")
        return waiting

    def try_freeze(self, now_s: float) -> OwnSnapshot | None:
        """Freeze the pending step if its samples are in or its timeout ran out; the new
        snapshot, or None (nothing frozen now)."""
        if self.pending is None:
            return None
        ready = not self.not_ready()
        if not ready and now_s - self.pending_since_s < self.timeout_s:
            return None
        episode, step, stamp_s = self.pending
        self.pending = None
        payload, robot = self.tracks[PAYLOAD], self.tracks[ROBOT]
        fields, stale = None, True
        try:
            # At t_k: the samples up to the step's stamp (lockstep: every sample there is).
            bodies = [BodyEstimate.of(t.estimate(until_s=stamp_s)) for t in (payload, robot)]
        except ValueError:
            bodies = None  # no pose of a body (up to t_k) yet: nothing to deliver
        if bodies is not None:
            stale = stamp_s - robot.last_stamp > self.stale_after_s
            fields = self.builder.fields(
                bodies[0], [bodies[1]], self.applied[None, :].copy(), [self.index]
            )[0]
        self.snapshot = OwnSnapshot(episode, step, stamp_s, fields, stale, ready)
        return self.snapshot


# ---- serving ---------------------------------------------------------------------------------
@dataclass
class PeerAnswer:
    """One answer of a peer (mirrors ``et_interfaces/srv/PeerFields``'s response)."""

    accepted: bool
    error: str
    step: int
    stamp_s: float
    values: np.ndarray
    """``(D,)`` -1 wherever not delivered."""
    received: np.ndarray
    """``(L,)`` bool."""
    fields_returned: int


@dataclass
class Deferred:
    """A request taken before its step was frozen: answered by :meth:`PeerServer.on_frozen`
    or refused by :meth:`PeerServer.expire`."""

    token: int
    requester: int
    episode: int
    step: int
    field_mask: np.ndarray
    since_s: float

    @property
    def key(self) -> tuple[int, int]:
        return (self.episode, self.step)


@dataclass
class PeerLedger:
    """What one peer returned in the running episode (its share of eq. 10)."""

    episode: int = -1
    episode_cost: int = 0
    step_costs: dict[int, int] = field(default_factory=dict)

    def add(self, episode: int, step: int, fields: int) -> None:
        if episode != self.episode:
            self.episode, self.episode_cost, self.step_costs = episode, 0, {}
        self.episode_cost += fields
        self.step_costs[step] = self.step_costs.get(step, 0) + fields


class PeerServer:
    """Agent ``index``'s field service: its own fields, to the other agents of the team."""

    def __init__(self, index: int, num_agents: int, layout: FieldLayout, defer_s: float) -> None:
        self.index, self.num_agents, self.layout = index, num_agents, layout
        self.defer_s = defer_s
        self.snapshot: OwnSnapshot | None = None
        self.answered: set[tuple[int, int, int]] = set()
        """``(episode, step, requester)`` answered or waiting."""
        self.waiting: list[Deferred] = []
        self.ledger = PeerLedger()
        self.rejected = 0
        self._tokens = 0

    def _refuse(self, message: str) -> PeerAnswer:
        self.rejected += 1
        snap = self.snapshot
        return PeerAnswer(
            False,
            message,
            0 if snap is None else snap.step,
            0.0 if snap is None else snap.stamp_s,
            np.full(self.layout.num_dims, MASKED_VALUE),
            np.zeros(self.layout.num_fields, dtype=bool),
            0,
        )

    def handle(
        self, requester: int, episode: int, step: int, field_mask, now_s: float
    ) -> PeerAnswer | Deferred:
        """Serve, refuse, or defer (a :class:`Deferred`: its step is not frozen yet) one
        request."""
        n = self.num_agents
        if not 0 <= requester < n:
            return self._refuse(f"unknown requester id {requester} (agents are 0..{n - 1})")
        if requester == self.index:
            return self._refuse(
                f"agent {requester} asked itself: an agent reads its own fields from its own "
                "snapshot"
            )
        if len(field_mask) != self.layout.num_fields:
            return self._refuse(
                f"field_mask has length {len(field_mask)}, expected L = {self.layout.num_fields}"
            )
        key = (episode, step)
        if (episode, step, requester) in self.answered:
            return self._refuse(f"agent {requester} already requested step {step}")
        snap = self.snapshot
        if snap is not None and key == snap.key:
            self.answered.add((episode, step, requester))
            return self._serve(requester, field_mask)
        if snap is None or key > snap.key:
            self.answered.add((episode, step, requester))
            self._tokens += 1
            deferred = Deferred(
                self._tokens, requester, episode, step, np.asarray(field_mask, bool), now_s
            )
            self.waiting.append(deferred)
            return deferred
        return self._refuse(
            f"request for episode {episode} step {step}; this peer is at episode "
            f"{snap.episode} step {snap.step}"
        )

    def _serve(self, requester: int, field_mask) -> PeerAnswer:
        snap = self.snapshot
        z = np.asarray(field_mask, dtype=bool)
        error = ""
        if snap.fields is None:
            delivered, error = np.zeros_like(z), "no pose of this robot or the payload yet"
        elif snap.stale:
            delivered, error = (
                np.zeros_like(z),
                f"stale pose: fields of agent {self.index} not delivered",
            )
        else:
            delivered = z
        dim_mask = delivered[list(self.layout.dim_index())]
        fields = snap.fields if snap.fields is not None else np.zeros(self.layout.num_dims)
        values = np.where(dim_mask, fields, MASKED_VALUE)
        returned = int(delivered.sum())
        self.ledger.add(snap.episode, snap.step, returned)
        return PeerAnswer(True, error, snap.step, snap.stamp_s, values, delivered, returned)

    def serve_self(self, field_mask) -> PeerAnswer:
        """The agent's own request (``w_ii = 1``): served from its snapshot without a network
        hop and charged as eq. (10) charges it (the snapshot must be frozen)."""
        return self._serve(self.index, field_mask)

    def on_frozen(self, snapshot: OwnSnapshot) -> list[tuple[Deferred, PeerAnswer]]:
        """A step was frozen: the waiting requests for it, answered; those for an earlier step,
        refused; later ones keep waiting."""
        self.snapshot = snapshot
        self.answered = {a for a in self.answered if a[:2] >= snapshot.key}
        done, still = [], []
        for deferred in self.waiting:
            if deferred.key == snapshot.key:
                done.append((deferred, self._serve(deferred.requester, deferred.field_mask)))
            elif deferred.key < snapshot.key:
                done.append(
                    (
                        deferred,
                        self._refuse(
                            f"request for step {deferred.step}: this peer froze step "
                            f"{snapshot.step} of episode {snapshot.episode} instead"
                        ),
                    )
                )
            else:
                still.append(deferred)
        self.waiting = still
        return done

    def expire(self, now_s: float) -> list[tuple[Deferred, PeerAnswer]]:
        """Refuse the requests that waited longer than ``defer_s`` for their step."""
        done, still = [], []
        for deferred in self.waiting:
            if now_s - deferred.since_s >= self.defer_s:
                message = f"step {deferred.step} not frozen within {self.defer_s:g} s"
                done.append((deferred, self._refuse(message)))
            else:
                still.append(deferred)
        self.waiting = still
        return done


# ---- requesting ------------------------------------------------------------------------------
@dataclass
class PeerCollection:
    """What agent ``index`` asked its peers for at one step, and what came back."""

    index: int
    episode: int
    step: int
    agent_mask: np.ndarray
    """``(N,)`` bool: w_i (the previous step's c_i > 0)."""
    field_mask: np.ndarray
    """``(L,)`` bool: z_i."""
    answers: dict[int, PeerAnswer] = field(default_factory=dict)
    own: np.ndarray | None = None
    """``(D,)`` the agent's own fields of this step (None: not frozen yet)."""
    own_received: np.ndarray | None = None
    """``(L,)`` what its self-request (``w_ii``) delivered (None: none)."""
    own_done: bool = False
    sent: set[int] = field(default_factory=set)
    """Peers the request has been sent to."""

    @property
    def targets(self) -> list[int]:
        """The peers to ask: ``w_ij = 1``, ``j != i``, when some field is selected."""
        if not self.field_mask.any():
            return []
        return [j for j in np.flatnonzero(self.agent_mask).tolist() if j != self.index]

    @property
    def self_requested(self) -> bool:
        return bool(self.agent_mask[self.index] and self.field_mask.any())

    def add(self, peer: int, answer: PeerAnswer) -> None:
        if peer in self.targets and peer not in self.answers:
            self.answers[peer] = answer

    def set_own(self, snapshot: OwnSnapshot, self_answer: PeerAnswer | None) -> None:
        """The agent's own step was frozen (``self_answer``: its self-request's, if any)."""
        self.own = None if snapshot.fields is None else snapshot.fields.copy()
        if self_answer is not None:
            self.own_received = self_answer.received.copy()
        self.own_done = True

    def complete(self) -> bool:
        """Every selected peer answered and the own step is frozen."""
        return self.own_done and all(j in self.answers for j in self.targets)

    def merge(self, num_agents: int, layout: FieldLayout) -> Answer:
        """What was received, as the client-server answer would carry it: ``others (N, D)``
        -1 where not received, ``received (N, L)``; a refused or missing answer is -1."""
        d, num_fields = layout.num_dims, layout.num_fields
        others = np.full((num_agents, d), MASKED_VALUE)
        received = np.zeros((num_agents, num_fields), dtype=bool)
        errors = []
        for j, answer in self.answers.items():
            if answer.accepted:
                others[j] = answer.values
                received[j] = answer.received
            if answer.error:
                errors.append(f"agent {j}: {answer.error}")
        if self.own_received is not None and self.own is not None:
            dim_mask = self.own_received[list(layout.dim_index())]
            others[self.index] = np.where(dim_mask, self.own, MASKED_VALUE)
            received[self.index] = self.own_received
        result = Answer(others, received, self.own)
        result.error = "; ".join(errors) or None
        return result


__all__ = [
    "SCENARIOS",
    "Deferred",
    "OwnSnapshot",
    "OwnSnapshotter",
    "PeerAnswer",
    "PeerCollection",
    "PeerLedger",
    "PeerServer",
]
