"""Physics sanity of the batched simulator."""

from __future__ import annotations

import dataclasses

import torch
from et_core.config import load_task_config
from et_core.tasks import make_env
from et_core.tasks.pushing.env import PushingEnv
from et_core.tasks.pushing.physics import circle_circle_forces, circle_square_contact


def test_transport_payload_pushed_then_released_comes_to_rest(transport):
    env = make_env(transport, 1, comm_mode="none")
    env.reset([0])
    push = torch.full((1, 4, env.action_dim), -1.0)
    push[..., :2] = torch.tensor([1.5, 0.0])
    for _ in range(5):
        env.step(push)
    assert env.velocity[0, 0] > 0.1
    moved = env.position.clone()
    release = push.clone()
    release[..., :2] = 0.0
    for _ in range(10):
        env.step(release)
    assert torch.all(env.velocity == 0) and torch.all(env.yaw_rate.abs() < 1e-6)
    resting = env.position.clone()
    assert resting[0, 0] > moved[0, 0]  # it slid on, then stopped
    for _ in range(5):
        env.step(release)
    assert torch.equal(env.position, resting)


def test_transport_below_static_friction_does_not_move(transport):
    env = make_env(transport, 1, comm_mode="none")
    env.reset([0])
    friction = transport.payload.friction_coefficient * transport.payload.mass_kg * 9.81
    action = torch.full((1, 4, env.action_dim), -1.0)
    action[..., 0] = 0.9 * friction / 4  # total force 90% of the Coulomb limit
    action[..., 1] = 0.0
    for _ in range(10):
        env.step(action)
    assert torch.all(env.position == 0)


def test_pushing_payload_comes_to_rest_after_robots_back_off():
    config = load_task_config("pushing", {"failure.enabled": False})
    env = make_env(config, 1, comm_mode="none")
    env.reset([3])
    forward = torch.full((1, 3, env.action_dim), -1.0)
    forward[..., 0], forward[..., 1] = 0.2, 0.0
    for _ in range(20):
        env.step(forward)
    assert env.velocity.norm() > 0.05
    backward = forward.clone()
    backward[..., 0] = -0.2
    for _ in range(10):
        env.step(backward)
    assert env.velocity.norm() == 0 and env.yaw_rate.abs() < 1e-4


def test_nothing_blows_up_over_ten_thousand_steps():
    generator = torch.Generator().manual_seed(0)
    for task in ("pushing", "transport"):
        config = load_task_config(task, {"timing.episode_steps": 10_000})
        env = make_env(config, 8, comm_mode="event")
        env.reset(list(range(8)))
        for _ in range(10_000):
            actions = torch.rand(8, env.num_agents, env.action_dim, generator=generator) * 4 - 2
            result = env.step(actions)  # out-of-range inputs are clamped to the bounds
        assert torch.isfinite(result.obs).all()
        assert torch.isfinite(env.full_state()).all()
        if isinstance(env, PushingEnv):
            speeds = env.robot_velocity.norm(dim=-1)
            # Robots can be shoved by contacts but never run away.
            assert speeds.max() < 1.0
            assert env.velocity.norm(dim=-1).max() < 1.0


def test_contact_forces_are_equal_and_opposite():
    generator = torch.Generator().manual_seed(1)
    rel = torch.rand(64, 3, 2, generator=generator) * 0.8 - 0.4
    fx, fy, torque = circle_square_contact(rel[..., 0], rel[..., 1], 0.25, 0.1, 300.0)
    assert (fx.abs() + fy.abs()).gt(0).any()
    # The payload feels minus the robots' force, and its torque is that reaction's moment.
    expected_torque = rel[..., 0] * (-fy) - rel[..., 1] * (-fx)
    assert torch.allclose(torque, expected_torque)
    pos = torch.rand(64, 5, 2, generator=generator) * 0.5
    total = circle_circle_forces(pos, 0.1, 20.0)
    assert total.abs().sum() > 0
    assert torch.allclose(total.sum(dim=1), torch.zeros(64, 2), atol=1e-5)  # pairs cancel


def test_penetration_force_magnitude():
    fx, fy, _ = circle_square_contact(
        torch.tensor([[0.33]]), torch.tensor([[0.0]]), 0.25, 0.1, 300.0
    )
    assert torch.allclose(fx, torch.tensor([[300.0 * 0.02]])) and fy.item() == 0.0
    fx, fy, _ = circle_square_contact(
        torch.tensor([[0.36]]), torch.tensor([[0.0]]), 0.25, 0.1, 300.0
    )
    assert fx.item() == 0.0  # no contact, no force


def test_failed_robot_stops_and_stays_an_obstacle(pushing):
    env = make_env(pushing, 1, comm_mode="none")
    env.reset([0])
    forward = torch.full((1, 3, env.action_dim), -1.0)
    forward[..., 0], forward[..., 1] = 0.2, 0.0
    for _ in range(env.failure_step):
        env.step(forward)
    assert env.robot_velocity[0, 0].norm() > 0.1  # robot 1 still drove until t = 5 s
    for _ in range(8):
        result = env.step(forward)
    # Its applied input is zero and it has braked to a stop.
    assert torch.equal(env.last_input[0, 0], torch.zeros(2))
    assert env.robot_velocity[0, 0].norm() < 1e-3
    assert result.obs[0, 0, 8 + 6].item() == 0.0  # its own u_v field reads 0
    # Driving robot 2 into it from above: robot 1 brakes, holds its place and pushes back (the
    # soft 20 N/m robot-robot spring gives 2 N at 0.1 m overlap, well under the 8 N brake).
    env_2 = make_env(
        dataclasses.replace(pushing, failure=dataclasses.replace(pushing.failure, time_s=0.0)),
        1,
        comm_mode="none",
    )
    env_2.reset([0])
    start = env_2.robot_position[0, 0].clone()
    env_2.robot_position[0, 1] = start + torch.tensor([0.0, 0.25])
    env_2.robot_yaw[0, 1] = -torch.pi / 2
    drive = torch.full((1, 3, env_2.action_dim), -1.0)
    drive[..., 0], drive[..., 1] = 0.0, 0.0
    drive[0, 1, 0] = 0.2
    for _ in range(3):  # 0.15 m closer: centres 0.10 m apart
        env_2.step(drive)
    contact, _, _ = env_2.contact_forces()
    assert contact[0, 0, 1] < -1.5  # robot 1 feels robot 2 pressing from above
    assert (env_2.robot_position[0, 0] - start).norm() < 1e-3
