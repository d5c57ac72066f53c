"""The graph's plain classes (no ROS): they reproduce the batched simulator exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from et_agent.agent_logic import AgentLogic
from et_core.config import load_task_config
from et_core.layout import assemble_observation
from et_core.mocap import REJECTION_REASONS, PoseRejected, PoseTrack
from et_core.tasks import make_env
from et_core.tasks.pushing.estimate import WorldEstimate
from et_core.tasks.pushing.heuristic import pushing_heuristic
from et_core.tasks.pushing.randomization import world_randomization_only
from et_core.tasks.pushing.world import PushingWorld
from et_server.server_logic import ObservationServer, Snapshot
from et_sim.sim_logic import Simulation, mocap_stamps

BODIES = ["payload", "robot_0", "robot_1", "robot_2"]


@pytest.fixture
def pushing():
    return load_task_config("pushing")


def test_pymunk_world_matches_the_batched_simulator(pushing):
    for seed in (0, 1):
        env = make_env(pushing, 1, comm_mode="none", dtype=torch.float64)
        env.reset([seed])
        world = PushingWorld(pushing, "spring")
        world.reset(seed)
        worst = 0.0
        for _ in range(pushing.timing.episode_steps):
            env.step(pushing_heuristic(env))
            for _ in range(pushing.timing.substeps):
                world.step(env.last_input[0].numpy())
            error = np.hypot(*(env.position[0].numpy() - np.array(world.payload.position)))
            worst = max(worst, error)
            assert np.allclose(
                env.robot_position[0].numpy(), [tuple(r.position) for r in world.robots], atol=1e-12
            )
        assert worst < 1e-12  # measured 7e-15 m: rounding only


def test_pymunk_world_draws_the_batched_simulators_randomized_episode():
    """With domain randomization (physics and failure; no measurement effects, which the graph
    has for real), the pymunk world runs the same episode as the batched simulator."""
    config = world_randomization_only(load_task_config("pushing-dr"))
    for seed in (3, 4):
        env = make_env(config, 1, comm_mode="none", dtype=torch.float64)
        env.reset([seed])
        sim = Simulation(config)
        sim.reset(seed=seed, episode=0, start_s=0.0)
        draw = sim.world.draw
        assert draw == env.draws[0] and draw.payload_mass_scale != 1.0
        assert sim.world.payload.mass == pytest.approx(
            config.payload.mass_kg * draw.payload_mass_scale
        )
        for _ in range(60):
            actions = pushing_heuristic(env)
            env.step(actions)
            for _ in range(config.timing.substeps):
                sim.advance_substep(actions[0, :, :2].numpy())
            # The failed robot's input is zero in both from the drawn step on.
            assert np.array_equal(sim.world.applied_input, env.last_input[0].numpy())
        assert draw.failure_step < 60 and not sim.world.applied_input[draw.failed_robot].any()
        assert np.allclose(
            env.robot_position[0].numpy(), [tuple(r.position) for r in sim.world.robots], atol=1e-9
        )


def test_both_simulators_clamp_commands_to_the_exact_bounds(pushing):
    # A float32 bound (0.2 -> 0.2000000030) once made every saturated command differ between the
    # graph and the batched simulator, and the episodes diverged.
    sim = Simulation(pushing)
    sim.reset(seed=0, episode=0, start_s=0.0)
    too_fast = np.array([[9.0, 9.0], [-9.0, -9.0], [0.1, 0.1]])
    env = make_env(pushing, 1, dtype=torch.float64)
    clamped = env.clamp_control(torch.from_numpy(too_fast)).numpy()
    assert (
        clamped.tolist()
        == sim.applied_inputs(too_fast).tolist()
        == [
            [0.2, 0.5],
            [-0.2, -0.5],
            [0.1, 0.1],
        ]
    )


def test_rigid_contacts_keep_robots_out_of_the_payload(pushing):
    from et_core.tasks.pushing.physics import circle_square_contact

    world = PushingWorld(pushing, "rigid")
    world.reset(0)
    deepest = 0.0
    for _ in range(100):
        world.step(np.array([[0.2, 0.0]] * 3))
        p = world.payload
        rel = [(r.position - p.position).rotated(-p.angle) for r in world.robots]
        qx = torch.tensor([[v.x for v in rel]], dtype=torch.float64)
        qy = torch.tensor([[v.y for v in rel]], dtype=torch.float64)
        fx, fy, _ = circle_square_contact(qx, qy, 0.25, 0.1, 1.0)  # stiffness 1: |f| = depth
        deepest = max(deepest, float(torch.hypot(fx, fy).max()))
    # They touch it, and pymunk keeps them out (a few cm of soft overlap under 8 N of drive;
    # without contacts they would drive straight through, 20 cm deep).
    assert 0.0 < deepest < 0.03


def _world_from_env(env) -> WorldEstimate:
    return WorldEstimate(
        payload_xy=env.position[0].numpy(),
        payload_yaw=float(env.yaw[0]),
        payload_velocity=env.velocity[0].numpy(),
        payload_yaw_rate=float(env.yaw_rate[0]),
        robot_xy=env.robot_position[0].numpy(),
        robot_yaw=env.robot_yaw[0].numpy(),
        robot_velocity=env.robot_velocity[0].numpy(),
        robot_yaw_rate=env.robot_yaw_rate[0].numpy(),
        applied_input=env.last_input[0].numpy(),
    )


def test_server_and_assembly_reproduce_env_observations(pushing):
    """Fields served for the env's own receive mask give exactly env.observe()."""
    env = make_env(pushing, 1, comm_mode="event", dtype=torch.float64)
    env.reset([3])
    generator = torch.Generator().manual_seed(0)
    server = ObservationServer(pushing, BODIES)
    for step in range(30):
        actions = pushing_heuristic(env)
        actions[..., 2:] = torch.rand(1, 3, 9, generator=generator, dtype=torch.float64) * 2 - 1
        result = env.step(actions)
        snapshot_step = step + 1
        world = _world_from_env(env)
        broadcast, fields = server.builder.build(world.bodies(), world.applied_input)
        server.snapshot = Snapshot(0, snapshot_step, 0.0, broadcast, fields, [])
        mask = env.held_mask[0].numpy()  # (N, N, L): what the env delivers for this step
        for i in range(3):
            w = mask[i].any(axis=1)
            z = mask[i].any(axis=0)
            assert np.array_equal(mask[i], w[:, None] & z[None, :])  # it is an outer product
            answer = server.handle_request(i, snapshot_step, w.tolist(), z.tolist())
            assert answer.accepted, answer.error
            assert answer.fields_returned == int(mask[i].sum())
            obs = assemble_observation(
                broadcast,
                answer.own_values,
                answer.values.reshape(3, -1),
                answer.received.reshape(3, -1),
                server.layout,
            )
            np.testing.assert_allclose(obs, result.obs[0, i].numpy(), atol=1e-6)


def test_server_rejects_bad_requests_and_poses(pushing):
    server = ObservationServer(pushing, BODIES)
    assert not server.handle_request(0, 0, [True] * 3, [True] * 6).accepted  # no snapshot yet
    for name in BODIES:
        assert server.on_pose(name, 0.0, 0.0, 0.0, 0.0) is None
    server.freeze(0, 0.0)
    answer = server.handle_request(7, 0, [True] * 3, [True] * 6)
    assert not answer.accepted and "unknown requester id 7" in answer.error
    answer = server.handle_request(1, 0, [True] * 3, [True] * 6, endpoint=0)
    assert not answer.accepted and "requester id 1 on agent 0's request service" in answer.error
    answer = server.handle_request(0, 0, [True] * 2, [True] * 6)
    assert not answer.accepted and "agent_mask has length 2, expected N = 3" in answer.error
    answer = server.handle_request(0, 0, [True] * 3, [True] * 5)
    assert not answer.accepted and "field_mask has length 5, expected L = 6" in answer.error
    answer = server.handle_request(0, 4, [True] * 3, [True] * 6)
    assert not answer.accepted and "the snapshot is step 0" in answer.error
    assert server.handle_request(0, 0, [True, False, False], [True] + [False] * 5).accepted
    answer = server.handle_request(0, 0, [True] * 3, [True] * 6)
    assert not answer.accepted and "already requested step 0" in answer.error
    assert server.ledger.episode_cost == 1  # rejected requests cost nothing
    error = server.on_pose("robot_1", 0.1, math.nan, 0.0, 0.0)
    assert error and "non-finite" in error and server.rejected_poses == 1
    assert "unknown body" in server.on_pose("robot_9", 0.1, 0.0, 0.0, 0.0)


def test_stale_robot_is_not_delivered(pushing):
    server = ObservationServer(pushing, BODIES, stale_after_s=0.5)
    for name in BODIES:
        server.on_pose(name, 0.0, 0.0, 0.0, 0.0)
    for name in ("payload", "robot_0", "robot_2"):
        server.on_pose(name, 1.0, 0.0, 0.0, 0.0)
    snapshot = server.freeze(4, 1.0)
    assert snapshot.stale_bodies == ["robot_1"]
    answer = server.handle_request(0, 4, [True] * 3, [True] * 6)
    assert answer.accepted and "stale pose" in answer.error
    received = answer.received.reshape(3, 6)
    assert received[0].all() and received[2].all() and not received[1].any()
    assert answer.fields_returned == 12


def test_pose_track_estimates_velocity_and_unwraps_yaw():
    track = PoseTrack(window=2)
    track.add(0.0, 1.0, 2.0, math.pi - 0.01)
    track.add(0.5, 1.25, 1.5, -math.pi + 0.01)  # crossed +-pi: yaw rate +0.04 rad/s, not -12
    _, _, velocity, yaw_rate = track.estimate()
    assert np.allclose(velocity, [0.5, -1.0]) and yaw_rate == pytest.approx(0.04)
    with pytest.raises(ValueError, match="older"):
        track.add(0.2, 0.0, 0.0, 0.0)


def test_pose_sanity_rejects_and_counts_every_reason(pushing):
    """Each implausible sample is rejected with its reason, counted per body and reason, and
    the track keeps its good pose."""
    server = ObservationServer(pushing, BODIES)
    for name in BODIES:
        assert server.on_pose(name, 1.0, 0.0, 0.0, 0.0, now_s=1.0) is None
    # (stamp [s], x [m], yaw [rad], quaternion norm)
    bad = {
        "non-finite": (1.01, math.inf, 0.0, 1.0),
        "negative stamp": (-3.0, 0.0, 0.0, 1.0),
        "bad quaternion": (1.01, 0.0, 0.0, 0.0),
        "future stamp": (1e9, 0.0, 0.0, 1.0),
        "jump": (1.01, 1e12, 0.0, 1.0),
        "out of order": (0.5, 0.0, 0.0, 1.0),
    }
    assert set(bad) == set(REJECTION_REASONS)
    for reason, (stamp, x, yaw, norm) in bad.items():
        error = server.on_pose("robot_1", stamp, x, 0.0, yaw, now_s=1.0, quaternion_norm=norm)
        assert error and f"({reason}, 1 so far)" in error, error
        assert server.last_rejection == ("robot_1", reason)
    assert server.rejections == {("robot_1", r): 1 for r in bad}
    assert server.rejected_poses == len(bad)
    assert server.tracks["robot_1"].estimate()[0].tolist() == [0.0, 0.0]
    assert server.on_pose("robot_1", 1.05, 0.01, 0.0, 0.0, now_s=1.05) is None  # moves on
    # Logging is throttled per body and reason: the first, then one per second.
    assert server.log_due(("robot_1", "jump"), 0.0)
    assert not server.log_due(("robot_1", "jump"), 0.5)
    assert server.log_due(("robot_1", "out of order"), 0.5)
    assert server.log_due(("robot_1", "jump"), 1.01)


def test_a_single_bad_sample_cannot_freeze_a_track(pushing):
    """A payload pose stamped far in the future, accepted where the receiver's clock is not on
    the stamps' time base (a lockstep simulator's /clock): the real poses after it agree with
    each other, so after ``reseed_after`` of them the track restarts from them."""
    track = PoseTrack(window=2, limits=pushing.mocap)
    track.add(0.0, 0.0, 0.0, 0.0)
    track.add(1e9, 0.0, 0.0, 0.0)  # the bad sample
    for k in range(1, pushing.mocap.reseed_after):
        with pytest.raises(PoseRejected, match="older"):
            track.add(0.01 * k, 0.001 * k, 0.0, 0.0)
    track.add(0.01 * pushing.mocap.reseed_after, 0.001 * pushing.mocap.reseed_after, 0.0, 0.0)
    xy, _, velocity, _ = track.estimate()
    assert track.reseeds == 1 and track.last_stamp == pytest.approx(0.03)
    assert np.allclose(xy, [0.003, 0.0]) and np.allclose(velocity, [0.1, 0.0])
    # A teleport (1e12 m) is a jump; real samples after it keep the track going without reseed.
    with pytest.raises(PoseRejected, match="moved"):
        track.add(0.04, 1e12, 0.0, 0.0)
    track.add(0.05, 0.005, 0.0, 0.0)
    assert track.reseeds == 1 and track.last_stamp == pytest.approx(0.05)


def test_agent_schedules_and_event_requests(pushing, tmp_path):
    from et_core.networks import Actor
    from et_core.policy import load_policy, save_policy
    from et_core.tasks import make_env as _make

    env = _make(pushing, 1, comm_mode="event")
    torch.manual_seed(0)
    actor = Actor(3, env.obs_dim, env.action_dim)
    save_policy(tmp_path / "p", actor, env, "event", 64, 4, {})
    policy = load_policy(tmp_path / "p", pushing)
    agent = AgentLogic(1, pushing, policy, env.field_layout)
    w, z = agent.request_for(0)
    assert not w.any() and not z.any()  # nothing chosen yet at step 0
    obs = env.reset([0])
    decision = agent.decide(
        env.broadcast()[0].numpy(),
        env.agent_fields()[0, 1].numpy(),
        -np.ones((3, 8)),
        np.zeros((3, 6), dtype=bool),
    )
    np.testing.assert_allclose(decision.observation, obs[0, 1].numpy(), atol=1e-6)
    w, z = agent.request_for(1)
    assert np.array_equal(w, decision.c > 0) and np.array_equal(z, decision.d > 0)
    high = AgentLogic(0, pushing, policy, env.field_layout)
    high.mode = "low"
    assert high.request_for(20)[0].all() and not high.request_for(21)[0].any()


def test_simulation_failure_and_mocap_grid(pushing):
    sim = Simulation(pushing)
    sim.reset(seed=0, episode=0, start_s=10.0)
    assert sim.applied_inputs(np.full((3, 2), 0.1))[0].tolist() == [0.1, 0.1]
    sim.step = sim.failure_step
    assert sim.applied_inputs(np.full((3, 2), 0.1))[0].tolist() == [0.0, 0.0]
    assert sim.applied_inputs(np.full((3, 2), 9.0))[1].tolist() == [0.2, 0.5]  # clamped
    stamps = mocap_stamps(10.0, 10.05, 120.0, 10.0)
    assert len(stamps) == 6 and stamps[-1] == pytest.approx(10.05)


def test_a_repeated_reset_is_recognised_until_the_episode_ends(pushing):
    sim = Simulation(pushing)
    assert not sim.is_running(0, 7)  # nothing started yet
    sim.reset(seed=7, episode=0, start_s=0.0)
    assert sim.is_running(0, 7)
    assert not sim.is_running(1, 7) and not sim.is_running(0, 8)  # another episode: restart
    for _ in range(sim.steps_per_episode * sim.substeps):
        sim.advance_substep(np.zeros((3, 2)))
    assert sim.done and not sim.is_running(0, 7)  # ended: the same reset runs it again


def test_goal_can_be_moved(pushing):
    world = PushingWorld(pushing)
    world.reset(0)
    assert world.distance_to_goal() == pytest.approx(2.5)
    world.goal_m = (0.0, 1.0)
    assert world.distance_to_goal() == pytest.approx(1.0)
    server = ObservationServer(pushing, BODIES)
    for name in BODIES:
        server.on_pose(name, 0.0, 0.0, 0.0, 0.0)
    before = server.freeze(0, 0.0).broadcast[6:8]
    server.builder.set_goal(0.0, 1.0)
    after = server.freeze(0, 0.0).broadcast[6:8]
    assert before.tolist() == pytest.approx([2.5, 0.0]) and after.tolist() == pytest.approx([0, 1])


def test_agent_default_node_names_are_unique_per_robot():
    from et_agent.agent_node import default_node_name

    assert default_node_name(["agent_node", "--ros-args", "-p", "agent_index:=2"]) == (
        "et_agent_robot_2"
    )
    argv = ["x", "--ros-args", "-p", "agent_index:=1", "-p", "robot_name:=turtle_a"]
    assert default_node_name(argv) == "et_agent_turtle_a"
    assert default_node_name(["agent_node"]) == "et_agent_robot_0"


def test_step_cycle_decides_one_step_at_a_time():
    """The agent's request/answer protocol without ROS: a re-sent broadcast of the step being
    decided is ignored, of the step decided last is answered again, a new one starts a step;
    the budget counts from the broadcast's arrival; an answer to another broadcast is late."""
    from et_agent.agent_logic import BroadcastKind, PendingStep, StepCycle

    cycle = StepCycle(budget_s=0.05)
    masks = (np.array([True, False, True]), np.ones(8, dtype=bool))
    first, second = object(), object()
    assert cycle.classify(0, 0) is BroadcastKind.NEW
    cycle.start(PendingStep(0, 0, 10.0, *masks, broadcast=first))
    assert cycle.classify(0, 0) is BroadcastKind.DECIDING
    assert cycle.is_pending(first) and not cycle.is_pending(second)
    with pytest.raises(RuntimeError, match="still pending"):
        cycle.start(PendingStep(0, 1, 10.0, *masks))
    assert not cycle.overdue(10.04) and cycle.overdue(10.06)
    taken = cycle.take()
    assert taken.key == (0, 0) and taken.requested_count() == 16 and cycle.pending is None
    assert cycle.classify(0, 0) is BroadcastKind.DECIDED
    assert cycle.classify(0, 1) is BroadcastKind.NEW and cycle.classify(1, 0) is BroadcastKind.NEW
    assert not cycle.overdue(99.0) and not cycle.is_pending(first)
    with pytest.raises(RuntimeError, match="no step"):
        cycle.take()


def test_answer_decoding_counts_what_did_not_arrive():
    """An accepted answer is reshaped to (N, D) / (N, L); a rejected or missing one reads -1
    and received nothing, its error kept; missed = requested - received."""
    from et_agent.agent_logic import Answer, PendingStep

    n, d, num_fields = 3, 8, 8
    pending = PendingStep(0, 4, 0.0, np.array([True, True, False]), np.ones(8, dtype=bool))
    received = np.zeros((n, num_fields), dtype=bool)
    received[1] = True  # agent 1's fields arrived, agent 0's were lost
    values = np.full((n, d), -1.0)
    values[1] = np.arange(d)
    answer = Answer.decode(True, values.ravel(), received.ravel(), np.ones(d), "", (n, d, 8))
    assert answer.error is None and np.array_equal(answer.others, values)
    assert answer.received.shape == (n, num_fields) and answer.own.shape == (d,)
    assert answer.missed_fields(pending) == 8
    rejected = Answer.decode(False, [], [], [], "requester 7 unknown", (n, d, num_fields))
    assert rejected.error == "requester 7 unknown" and rejected.own is None
    assert np.all(rejected.others == -1.0) and not rejected.received.any()
    assert rejected.missed_fields(pending) == 16
    assert Answer.none(n, d, num_fields).missed_fields(pending) == 16


def test_lockstep_barrier_waits_for_every_live_agent(pushing):
    """The simulator's lockstep rule without ROS: a step advances once every live agent has
    answered it; late and malformed answers are ignored; a silent agent declared lost no
    longer holds the team up, its robot gets zero, and it is back when it answers again."""
    from et_sim.sim_logic import AckOutcome, LockstepBarrier

    sim = Simulation(pushing)
    sim.reset(seed=0, episode=3, start_s=0.0)
    barrier = LockstepBarrier(sim)
    assert barrier.accept(3, 0, 0, [0.1, 0.2]) is AckOutcome.ACCEPTED
    assert barrier.accept(2, 0, 1, [0.1, 0.2]) is AckOutcome.LATE
    assert barrier.accept(3, 1, 1, [0.1, 0.2]) is AckOutcome.LATE
    assert barrier.accept(3, 0, 5, [0.1, 0.2]) is AckOutcome.MALFORMED
    assert barrier.accept(3, 0, 1, [0.1]) is AckOutcome.MALFORMED
    assert barrier.missing() == {1, 2} and not barrier.complete()
    assert barrier.accept(3, 0, 1, [0.3, 0.0]) is AckOutcome.ACCEPTED
    assert barrier.declare_lost() == {2} and sim.lost == {2} and barrier.complete()
    assert np.array_equal(barrier.commands(), [[0.1, 0.2], [0.3, 0.0], [0.0, 0.0]])
    barrier.clear()
    assert barrier.missing() == {0, 1}
    assert barrier.accept(3, 0, 2, [0.0, 0.1]) is AckOutcome.BACK and sim.lost == set()


def test_realtime_commands_act_from_their_arrival_and_go_to_zero_when_stale():
    """Real time: a command acts from when it arrived (its share of the dynamics step), is
    held until the next, and goes to zero once older than the bound; never received: zero."""
    from et_sim.sim_logic import CommandHold

    hold = CommandHold(3, stale_after_s=0.5)
    hold.set(0, 9.80, [0.2, 0.1])
    hold.set(1, 9.40, [0.3, -0.1])
    hold.set(0, 10.02, [0.4, 0.0])  # arrives 20 ms into the step [10.0, 10.1]
    u = hold.mean(10.0, 10.1)
    assert u[0].tolist() == pytest.approx([0.2 * 0.2 + 0.4 * 0.8, 0.1 * 0.2])
    assert u[1].tolist() == [0.0, 0.0]  # stale from 9.9 on
    assert u[2].tolist() == [0.0, 0.0]
    assert hold.mean(10.1, 10.2)[0].tolist() == pytest.approx([0.4, 0.0])
    assert hold.mean(10.5, 10.6)[0].tolist() == pytest.approx([0.4 * 0.2, 0.0])  # stale at 10.52
    hold.clear()
    assert not hold.mean(10.6, 10.7).any()


def test_freeze_trigger_waits_for_the_step_or_its_timeout(pushing):
    """The server's step protocol without ROS: a new tick is armed, a re-sent one of the
    pending step is nothing new, one of the frozen step is re-broadcast, another episode's is
    ignored; the snapshot freezes when the data is ready or after the timeout."""
    from types import SimpleNamespace

    from et_server.server_logic import FreezeTrigger, TickKind, inputs_ready

    server = ObservationServer(pushing, BODIES)
    server.reset(2)
    trigger = FreezeTrigger(timeout_s=0.5)
    assert trigger.classify(server, 1, 0) is TickKind.OTHER_EPISODE
    assert trigger.classify(server, 2, 0) is TickKind.NEW
    assert not trigger.due(0.0, ready=True)  # nothing armed
    trigger.arm(SimpleNamespace(step=0), now_s=10.0)
    assert trigger.classify(server, 2, 0) is TickKind.PENDING
    assert not trigger.due(10.4, ready=False) and trigger.due(10.4, ready=True)
    assert trigger.due(10.5, ready=False) and trigger.waited_s(10.5) == 0.5
    trigger.clear()
    server.snapshot = Snapshot(2, 0, 0.0, np.zeros(8), np.zeros((3, 8)), [])
    assert trigger.classify(server, 2, 0) is TickKind.FROZEN
    assert trigger.classify(server, 2, 1) is TickKind.NEW
    assert inputs_ready([1.0, 1.0 - 1e-7, 2.0], 1.0)
    assert not inputs_ready([1.0, None, 2.0], 1.0) and not inputs_ready([0.99, 1.0, 1.0], 1.0)


def test_resend_until_every_agent_asked_and_server_state_round_trip(pushing, tmp_path):
    """The broadcast is re-sent while an agent has not asked for its step; a restarted
    server resumes the episode, ledger and goal it saved; a broken state file is one error."""
    from et_server.server_logic import CostLedger, ServerState, resend_due

    server = ObservationServer(pushing, BODIES)
    server.reset(5)
    server.answered |= {(0, 3), (1, 3), (2, 2)}
    assert resend_due(server, 3, now_s=1.3, sent_s=1.0, resend_after_s=0.2)
    assert not resend_due(server, 3, now_s=1.1, sent_s=1.0, resend_after_s=0.2)
    server.answered.add((2, 3))
    assert not resend_due(server, 3, now_s=9.0, sent_s=1.0, resend_after_s=0.2)
    server.ledger = CostLedger(24, {0: 16, 1: 8})
    server.builder.set_goal(2.2, 0.1)
    path = str(tmp_path / "state.json")
    ServerState.of(server).save(path)
    restarted = ObservationServer(pushing, BODIES)
    state = ServerState.load(path)
    assert state.episode == 5 and state.goal_m == (2.2, 0.1)
    state.restore(restarted)
    assert restarted.episode == 5 and restarted.ledger == CostLedger(24, {0: 16, 1: 8})
    assert restarted.builder.goal_m == (2.2, 0.1)
    (tmp_path / "broken.json").write_text('{"episode": 5}')
    with pytest.raises(ValueError, match="cannot resume from .*broken.json"):
        ServerState.load(str(tmp_path / "broken.json"))
    # Timer trigger (robot mode): the step the team is at follows from step 0's time.
    ServerState.of(server, started_s=100.0).save(path)
    timed = ServerState.load(path)
    assert timed.started_s == 100.0 and timed.step_at(100.1, 0.25) == 1
    assert timed.step_at(110.0, 0.25) == 41  # steps 0-40 frozen by then; 41 is next
    with pytest.raises(ValueError, match="no timer episode"):
        state.step_at(110.0, 0.25)


def test_a_restarted_server_resumes_with_the_pose_history_it_saved(pushing, tmp_path):
    """A server killed after freezing step k - 1 saved the poses its velocity estimate used;
    restarted, it gets only step k's re-sent pose before it freezes (lockstep), and with the
    saved history its snapshot of step k is the uninterrupted server's (exactly, for bodies
    moving at constant velocity and yaw rate); without it every body would stand still."""
    from et_server.server_logic import ServerState

    period_s, mocap_hz, k = pushing.timing.control_period_s, 120.0, 8
    velocity = {name: (0.02 * i + 0.05, -0.03 * i, 0.1 * i - 0.2) for i, name in enumerate(BODIES)}

    def pose(name: str, t: float) -> tuple[float, float, float, float]:
        vx, vy, w = velocity[name]
        return (t, 1.0 + vx * t, 0.5 + vy * t, math.remainder(3.0 + w * t, 2 * math.pi))

    def feed(server: ObservationServer, stamps) -> None:
        for t in stamps:
            for name in BODIES:
                assert server.on_pose(name, *pose(name, t)) is None

    grid = [i / mocap_hz for i in range(int(k * period_s * mocap_hz) + 1)]
    before_k = [t for t in grid if t <= (k - 1) * period_s + 1e-9]
    uninterrupted, killed = ObservationServer(pushing, BODIES), ObservationServer(pushing, BODIES)
    for server in (uninterrupted, killed):
        server.reset(3)
        feed(server, before_k)
        server.freeze(k - 1, (k - 1) * period_s)
    ServerState.of(killed).save(str(tmp_path / "state.json"))
    feed(uninterrupted, [t for t in grid if t > (k - 1) * period_s + 1e-9])
    expected = uninterrupted.freeze(k, k * period_s)
    assert np.abs(expected.broadcast).max() > 0

    def restarted(state: ServerState) -> Snapshot:
        server = ObservationServer(pushing, BODIES)
        feed(server, [k * period_s])  # the simulator re-sends step k's poses and its tick
        state.restore(server)
        return server.freeze(k, k * period_s)

    state = ServerState.load(str(tmp_path / "state.json"))
    assert [len(state.poses[name]) for name in BODIES] == [2, 2, 2, 2]
    resumed = restarted(state)
    assert np.allclose(resumed.broadcast, expected.broadcast, atol=1e-9)
    assert np.allclose(resumed.fields, expected.fields, atol=1e-9)
    state.poses = {}  # as before the history was saved: the velocities come out as zero
    assert not np.allclose(restarted(state).fields, expected.fields, atol=1e-3)
    (tmp_path / "nan.json").write_text(
        '{"episode": 3, "ledger": {"episode_cost": 0, "step_costs": {}},'
        ' "poses": {"payload": [[0.0, NaN, 0.0, 0.0]]}}'
    )
    with pytest.raises(ValueError, match="cannot resume from .*nan.json.*finite"):
        ServerState.load(str(tmp_path / "nan.json"))


def test_the_estop_latch_file_survives_a_restart_and_fails_safe(tmp_path):
    """An agent restarted after a crash reads the latch its predecessor wrote: engaged stays
    engaged; no file is released; a file it cannot read counts as engaged."""
    from et_agent.safety import LatchFile

    latch = LatchFile(str(tmp_path / "robot_0.estop"))
    assert not latch.engaged()
    latch.save(True)
    assert LatchFile(latch.path).engaged()
    latch.save(False)
    assert not LatchFile(latch.path).engaged()
    (tmp_path / "garbled.estop").write_text("???")
    assert LatchFile(str(tmp_path / "garbled.estop")).engaged()
    assert LatchFile(str(tmp_path)).engaged()  # a directory: unreadable, so stop
