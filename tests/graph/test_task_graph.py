"""Every registered task's graph parts (issue 30): its world, snapshot builder and command,
found through the registry, reproduce its batched env (no ROS here)."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
import torch
from et_core.config import load_task_config
from et_core.mocap import PoseTrack
from et_core.tasks import TASKS, command_spec, heuristic_for, make_env, make_snapshot_builder
from et_core.tasks.graph import COMMAND_KINDS, BodyEstimate, body_names
from et_server.server_logic import ObservationServer
from et_sim.sim_logic import Simulation, mocap_stamps

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("task", sorted(TASKS))
def test_each_task_provides_its_graph_parts(task):
    entry = TASKS[task]
    assert entry.world_path and entry.snapshot_path, f"{task}: no world or snapshot builder"
    assert command_spec(task).kind in COMMAND_KINDS
    builder = make_snapshot_builder(task)
    env = make_env(task, 1)
    assert builder.layout == env.field_layout
    assert tuple(builder.broadcast_labels) == tuple(env.broadcast_labels)


def test_the_nodes_import_no_task_internals():
    """The simulator, server and agents find a task through the registry only."""
    for package in ("et_sim", "et_server", "et_agent", "et_ros"):
        for path in (ROOT / "ros_ws" / "src" / package / package).glob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.ImportFrom) and node.module:
                    parts = node.module.split(".")
                    assert parts[:2] != ["et_core", "tasks"] or parts[2:] in ([], ["graph"]), (
                        f"{path.name} imports {node.module}"
                    )


def _mocap_episode(task: str, seed: int, rate_hz: float = 40.0):
    """One heuristic episode through the graph's Simulation and the server's logic fed with
    the world's mocap samples, beside the batched env (float64)."""
    config = load_task_config(task)
    env = make_env(config, 1, comm_mode="high", dtype=torch.float64)
    obs = env.reset([seed])
    sim = Simulation(config)
    sim.reset(seed=seed, episode=0, start_s=0.0)
    server = ObservationServer(config, body_names(config.num_agents))
    server.reset(0, seed)
    for name, (x, y, yaw) in sim.world.poses().items():
        server.on_pose(name, 0.0, x, y, yaw)
    policy = heuristic_for(env)
    worst = 0.0
    for step in range(config.timing.episode_steps):
        snap = server.freeze(step, sim.step_time(step))
        fields = obs[0, 0, len(env.broadcast_labels) :].reshape(1 + config.num_agents, -1)[1:]
        worst = max(
            worst,
            float(np.abs(snap.broadcast - obs[0, 0, : len(env.broadcast_labels)].numpy()).max()),
            float(np.abs(snap.fields - fields.numpy()).max()),
        )
        actions = policy(obs, env)
        obs = env.step(actions).obs
        u = actions[0, :, :2].numpy()
        while True:
            before = sim.now_s
            completed = sim.advance_substep(u)
            for t in mocap_stamps(before, sim.now_s, rate_hz, sim.start_s):
                for name, pose in sim.poses_at(t).items():
                    server.on_pose(name, t, *pose)
            if completed:
                break
        for index, applied in enumerate(sim.world.applied_input):
            server.on_applied_input(index, *applied)
    return env, sim, worst


@pytest.mark.parametrize("task", ["transport", "pushing"])
def test_the_graph_world_and_server_reproduce_the_env(task):
    """World = env to rounding; the server's snapshots from the world's mocap samples = the
    env's high-mode observations (velocities from two samples of one dynamics step)."""
    env, sim, worst = _mocap_episode(task, seed=5)
    assert sim.done
    assert sim.world.distance_to_goal() == pytest.approx(env.final_distance()[0].item(), abs=1e-9)
    assert sim.performance == pytest.approx(env.episode_performance[0].item(), abs=1e-8)
    assert worst < 1e-8, worst


def test_transport_episodes_draw_their_goal_from_the_seed_in_world_and_server():
    config = load_task_config("transport")
    env = make_env(config, 2, dtype=torch.float64)
    env.reset([3, 4])
    for row, seed in enumerate((3, 4)):
        sim = Simulation(config)
        sim.reset(seed=seed, episode=row, start_s=0.0)
        builder = make_snapshot_builder(config)
        builder.reset(seed)
        assert np.allclose(sim.world.goal_m, env.goal()[row].numpy(), atol=0)
        assert np.allclose(builder.goal, env.goal()[row].numpy(), atol=0)
    builder.set_goal(0.5, -0.5)  # an operator's goal outlives the episode's draw
    builder.reset(9)
    assert builder.goal.tolist() == [0.5, -0.5]


def test_a_peer_computes_its_own_fields_exactly_as_the_server():
    """Fields of one robot (a peer's own, peer-to-peer) = that row of the server's."""
    for task in ("pushing", "transport"):
        config = load_task_config(task)
        builder = make_snapshot_builder(config)
        tracks = [PoseTrack() for _ in range(config.num_agents + 1)]
        rng = np.random.default_rng(0)
        for track in tracks:
            start = rng.uniform(-1, 1, size=3)
            for t in (0.0, 0.025):
                track.add(t, *(start + t * rng.uniform(-1, 1, size=3)))
        bodies = [BodyEstimate.of(track.estimate()) for track in tracks]
        applied = rng.uniform(-0.1, 0.1, size=(config.num_agents, 2))
        _, fields = builder.build(bodies, applied)
        for i in range(config.num_agents):
            own = builder.fields(bodies[0], [bodies[1 + i]], applied[i : i + 1], [i])[0]
            assert np.array_equal(own, fields[i])
