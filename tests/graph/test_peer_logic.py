"""The peer-to-peer scenario's plain classes (issue 30; no ROS): a peer measures its own fields
exactly as the server does, serves and charges them as eq. (10) does, and a requester's merged
answers are the client-server answer."""

from __future__ import annotations

import numpy as np
import pytest
from et_agent.peer_logic import (
    PAYLOAD,
    ROBOT,
    Deferred,
    OwnSnapshot,
    OwnSnapshotter,
    PeerCollection,
    PeerServer,
)
from et_core.config import load_task_config
from et_core.layout import MASKED_VALUE
from et_core.tasks.graph import body_names
from et_server.server_logic import ObservationServer, arrived
from et_sim.sim_logic import Simulation, mocap_stamps


@pytest.fixture
def pushing():
    return load_task_config("pushing")


def _feed(sim, server, peers, names, t):
    for name, pose in sim.poses_at(t).items():
        server.on_pose(name, t, *pose)
        for i, peer in enumerate(peers):
            if name == "payload":
                peer.on_pose(PAYLOAD, t, *pose)
            elif name == names[1 + i]:
                peer.on_pose(ROBOT, t, *pose)


def test_a_peer_freezes_its_own_fields_bit_for_bit_as_the_server(pushing):
    """Two episodes of mocap samples (40 Hz) into the server's logic and three peers: every
    step, every peer's fields are the server's row of its robot, exactly -- the second
    episode's first samples arriving before its first broadcast included (the peer restarts
    its tracks from the episode's start, as the server's reset does)."""
    n = pushing.num_agents
    names = body_names(n)
    server = ObservationServer(pushing, names)
    peers = [OwnSnapshotter(pushing, i) for i in range(n)]
    sim = Simulation(pushing)
    rng = np.random.default_rng(1)
    start = 0.0
    for episode in range(2):
        server.reset(episode, seed=episode)
        sim.reset(seed=episode, episode=episode, start_s=start)
        _feed(sim, server, peers, names, start)
        for i, peer in enumerate(peers):
            peer.on_applied(start, (0.0, 0.0))
        for step in range(25):
            t = sim.step_time(step)
            snap = server.freeze(step, t)
            for i, peer in enumerate(peers):
                assert peer.arm(episode, step, t, now_s=0.0)
                assert peer.not_ready() == []
                own = peer.try_freeze(now_s=0.0)
                assert own is not None and own.ready and not own.stale
                assert np.array_equal(own.fields, snap.fields[i]), (episode, step, i)
            u = rng.uniform(-0.2, 0.2, size=(n, 2))
            while True:
                before = sim.now_s
                done = sim.advance_substep(u)
                for s in mocap_stamps(before, sim.now_s, 40.0, sim.start_s):
                    _feed(sim, server, peers, names, s)
                if done:
                    break
            for i, applied in enumerate(sim.world.applied_input):
                server.on_applied_input(i, *applied)
                peers[i].on_applied(sim.step_time(step + 1), tuple(applied))
        start = sim.step_time(25) + pushing.timing.control_period_s


def test_a_peer_waits_for_its_samples_then_freezes_on_the_timeout(pushing):
    peer = OwnSnapshotter(pushing, 0, timeout_s=0.5)
    assert peer.arm(0, 0, 0.0, now_s=10.0)
    assert peer.try_freeze(now_s=10.1) is None
    assert set(peer.not_ready()) == {"pose of payload", "pose of robot", "applied input"}
    peer.on_pose(PAYLOAD, 0.0, 0.0, 0.0, 0.0)
    peer.on_applied(0.0, (0.0, 0.0))
    assert peer.not_ready() == ["pose of robot"]
    assert not peer.arm(0, 0, 0.0, now_s=10.2)  # armed already
    snap = peer.try_freeze(now_s=10.6)  # the timeout: nothing of the robot -> nothing served
    assert snap is not None and not snap.ready and snap.fields is None


def _snapshot(layout, step=3, episode=0, stale=False):
    fields = np.arange(layout.num_dims, dtype=float) + 10.0 * step
    return OwnSnapshot(episode, step, 0.25 * step, fields, stale, True)


def test_the_peer_service_serves_refuses_defers_and_charges(pushing):
    peer = OwnSnapshotter(pushing, 1)
    layout = peer.layout
    server = PeerServer(1, 3, layout, defer_s=1.0)
    z = np.zeros(layout.num_fields, dtype=bool)
    z[[0, 2]] = True
    # A request before the step is frozen waits for it ...
    early = server.handle(0, 0, 3, z.tolist(), now_s=0.0)
    assert isinstance(early, Deferred)
    # ... a second one of the same requester and step is refused, costs nothing.
    assert not server.handle(0, 0, 3, z.tolist(), now_s=0.0).accepted
    snap = _snapshot(layout)
    [(deferred, answer)] = server.on_frozen(snap)
    assert deferred is early and answer.accepted and answer.fields_returned == 2
    dims = np.asarray(layout.dim_index())
    expected = np.where(z[dims], snap.fields, MASKED_VALUE)
    assert np.array_equal(answer.values, expected)
    assert answer.received.tolist() == z.tolist()
    # Served at once once frozen; refused: duplicate, unknown requester, itself, bad mask,
    # an old step. None of them costs.
    assert server.handle(2, 0, 3, z.tolist(), now_s=0.1).fields_returned == 2
    for requester, step, mask, why in (
        (2, 3, z.tolist(), "already requested"),
        (7, 3, z.tolist(), "unknown requester"),
        (1, 3, z.tolist(), "asked itself"),
        (0, 3, [True], "length"),
        (0, 2, z.tolist(), "this peer is at"),
    ):
        refused = server.handle(requester, 0, step, mask, now_s=0.1)
        assert not refused.accepted and why in refused.error, refused.error
        assert refused.fields_returned == 0
    assert server.ledger.episode_cost == 4 and server.ledger.step_costs == {3: 4}
    # The self-request (w_ii = 1) is charged as eq. (10) charges it.
    assert server.serve_self(z.tolist()).fields_returned == 2
    assert server.ledger.episode_cost == 6
    # A request that waits too long is refused; one for a step frozen over is refused.
    late = server.handle(0, 0, 5, z.tolist(), now_s=1.0)
    skipped = server.handle(2, 0, 4, z.tolist(), now_s=1.0)
    assert isinstance(late, Deferred) and isinstance(skipped, Deferred)
    (d1, served), (d2, refused) = server.on_frozen(_snapshot(layout, step=5))
    assert d1 is late and served.accepted and served.step == 5
    assert d2 is skipped and not refused.accepted and "froze step 5" in refused.error
    assert server.expire(now_s=1.5) == []
    waiting = server.handle(2, 0, 6, z.tolist(), now_s=2.0)
    [(d, refused)] = server.expire(now_s=3.0)
    assert d is waiting and "not frozen within" in refused.error
    # A stale robot's fields are not delivered (nor charged); a new episode restarts the ledger.
    server.on_frozen(_snapshot(layout, step=0, episode=1, stale=True))
    stale = server.handle(0, 1, 0, z.tolist(), now_s=3.0)
    assert stale.accepted and stale.fields_returned == 0 and "stale" in stale.error
    assert not stale.received.any() and (stale.values == MASKED_VALUE).all()
    assert server.ledger.episode == 1 and server.ledger.episode_cost == 0


def test_merged_peer_answers_are_the_servers_answer(pushing):
    """What a requester merges from its peers' answers and its own snapshot is what the
    client-server answer to the same masks holds, and charges the same fields (eq. 10: the
    requester's own included when w_ii z_il = 1); a peer that did not answer is -1."""
    n = pushing.num_agents
    names = body_names(n)
    central = ObservationServer(pushing, names)
    central.reset(0)
    rng = np.random.default_rng(2)
    for name in names:
        for t in (0.0, 0.025, 0.05):
            central.on_pose(name, t, *(rng.uniform(-1, 1, 3)))
    for i in range(n):
        central.on_applied_input(i, *rng.uniform(-0.1, 0.1, 2))
    snap = central.freeze(0, 0.05)
    layout = central.layout
    peers = [PeerServer(j, n, layout, 1.0) for j in range(n)]
    for j, peer in enumerate(peers):
        peer.on_frozen(OwnSnapshot(0, 0, 0.05, snap.fields[j].copy(), False, True))
    for w, z in (
        ([1, 1, 1], [1, 0, 1, 0, 1, 0, 1]),
        ([0, 1, 1], [1, 1, 1, 1, 1, 1, 1]),
        ([1, 0, 0], [0, 0, 0, 1, 0, 0, 0]),
        ([0, 0, 0], [1, 1, 1, 1, 1, 1, 1]),
    ):
        w = np.asarray(w, bool)
        z = np.asarray((z + [0] * layout.num_fields)[: layout.num_fields], bool)
        for i in range(n):
            central.answered.clear()
            reference = central.handle_request(i, 0, w.tolist(), z.tolist())
            c = PeerCollection(i, 0, 0, w, z)
            charged = 0
            for j in c.targets:
                answer = peers[j].handle(i, 0, 0, z.tolist(), now_s=0.0)
                c.add(j, answer)
                charged += answer.fields_returned
            own = OwnSnapshot(0, 0, 0.05, snap.fields[i].copy(), False, True)
            self_answer = peers[i].serve_self(z.tolist()) if c.self_requested else None
            charged += 0 if self_answer is None else self_answer.fields_returned
            c.set_own(own, self_answer)
            assert c.complete()
            merged = c.merge(n, layout)
            assert np.array_equal(merged.others.reshape(-1), reference.values)
            assert np.array_equal(merged.received.reshape(-1), reference.received)
            assert np.array_equal(merged.own, reference.own_values)
            assert charged == reference.fields_returned
            for peer in peers:
                peer.answered.clear()
    # A peer that never answers: its fields are -1, the rest arrive.
    c = PeerCollection(0, 0, 0, np.ones(n, bool), np.ones(layout.num_fields, bool))
    c.add(1, peers[1].handle(0, 0, 0, [True] * layout.num_fields, now_s=0.0))
    c.set_own(OwnSnapshot(0, 0, 0.05, snap.fields[0].copy(), False, True), None)
    assert not c.complete()
    merged = c.merge(n, layout)
    assert (merged.others[2] == MASKED_VALUE).all() and not merged.received[2].any()
    assert np.array_equal(merged.others[1], snap.fields[1]) and merged.received[1].all()
    assert arrived(0.05, 0.05)


def test_a_late_freeze_estimates_at_the_steps_stamp(pushing):
    """Real time: samples after t_k can be in before the broadcast of step k is; the peer
    estimates at t_k from the samples up to it, as the server froze them."""
    names = body_names(pushing.num_agents)
    server = ObservationServer(pushing, names)
    peer = OwnSnapshotter(pushing, 1)
    rng = np.random.default_rng(4)
    start = {name: rng.uniform(-1, 1, 3) for name in names}
    rate = {name: rng.uniform(-0.1, 0.1, 3) for name in names}
    for k in range(12):
        t = k / 40
        for name in names:
            pose = start[name] + t * rate[name] + 1e-4 * rng.standard_normal(3)
            if t <= 0.25:
                server.on_pose(name, t, *pose)
            if name == "payload":
                peer.on_pose(PAYLOAD, t, *pose)
            elif name == names[2]:
                peer.on_pose(ROBOT, t, *pose)
    server.on_applied_input(1, 0.1, -0.2)
    peer.on_applied(0.25, (0.1, -0.2))
    snap = server.freeze(1, 0.25)
    assert peer.arm(0, 1, 0.25, now_s=0.0)
    own = peer.try_freeze(now_s=0.0)
    assert np.array_equal(own.fields, snap.fields[1])
