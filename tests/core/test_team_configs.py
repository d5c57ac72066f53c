"""Team-size configs (issues 30 and 33): pushing-6 is the paper's pushing task for six robots,
scaled so that it is as hard per robot (docs/tasks.md, "Team size")."""

from __future__ import annotations

import math

import pytest
import torch
from et_core.config import load_task_config
from et_core.rollout import run_episodes
from et_core.tasks import heuristic_for, make_env


@pytest.fixture
def six():
    return load_task_config("pushing-6")


def _friction_n(config) -> float:
    p = config.payload
    return p.friction_coefficient * p.mass_kg * config.gravity_mps2


def test_six_robots_carry_the_papers_load_per_robot(six, pushing):
    n, force = six.robots.count, six.robots.drive_force_n
    assert n == 6 and force == pushing.robots.drive_force_n
    friction = _friction_n(six)
    assert force < friction < (n - 1) * force  # one robot cannot push it, the team minus one can
    # ... with the paper's margin: the survivors of a failure push 1.70x the friction.
    paper_margin = (pushing.robots.count - 1) * force / _friction_n(pushing)
    assert (n - 1) * force / friction == pytest.approx(paper_margin, rel=1e-3)
    # Timing, communication, failure and goal are the paper's.
    for section in ("timing", "comm", "failure", "contacts", "episode"):
        assert getattr(six, section) == getattr(pushing, section), section
    assert six.success_radius_m == pushing.success_radius_m


def test_six_robots_start_behind_the_payload_touching_nothing(six):
    r, half = six.robots.radius_m, six.payload.side_m / 2
    positions = six.robots.initial_positions_m
    for i, (xi, yi) in enumerate(positions):
        assert xi < -half - r and abs(yi) < half  # behind the rear face, within its width
        for xj, yj in positions[i + 1 :]:
            assert math.hypot(xi - xj, yi - yj) > 2 * r
    # No payload yaw the episode draws reaches a robot.
    a = six.episode.initial_yaw_half_range_rad
    for k in range(-20, 21):
        yaw = a * k / 20
        c, s = math.cos(yaw), math.sin(yaw)
        for x, y in positions:
            bx, by = c * x + s * y, -s * x + c * y  # the robot in the payload's frame
            gap = math.hypot(max(abs(bx) - half, 0.0), max(abs(by) - half, 0.0)) - r
            assert gap > 0.05, (yaw, x, y)  # 6.6 cm at worst (the paper: 4.7 cm)


def _straight_push(name: str, pushers: int, steps: int = 60) -> float:
    """Payload x after ``steps`` control steps of config ``name`` in which the last ``pushers``
    robots drive straight ahead at full speed and the others stand (u = 0); no failure,
    payload yaw 0."""
    config = load_task_config(
        name,
        {
            "failure.enabled": False,
            "episode.initial_yaw_half_range_rad": 0.0,
            "timing.episode_steps": steps,
        },
    )
    n = config.robots.count
    env = make_env(config, 1, comm_mode="none", dtype=torch.float64)
    env.reset([0])
    actions = torch.full((1, n, env.action_dim), -1.0, dtype=torch.float64)
    actions[0, :, 1] = 0.0
    actions[0, n - pushers :, 0] = config.robots.max_speed_mps
    actions[0, : n - pushers, 0] = 0.0
    for _ in range(steps):
        env.step(actions)
    return float(env.position[0, 0])


def test_one_robot_cannot_push_the_six_robot_payload_and_five_can():
    assert _straight_push("pushing-6", 1) == pytest.approx(0.0, abs=1e-9)  # not a mm in 15 s
    assert _straight_push("pushing-6", 2) == pytest.approx(0.0, abs=1e-9)
    assert _straight_push("pushing-6", 5) > 2.0  # near full speed (0.2 m/s) once in contact


# C (eq. 10) of the fixed schedules: T * N * N * L = 150 * 6 * 6 * 6 every step, and the low
# rate's 8 exchanges (t = 0, 5, ..., 35 s) of N * N * L = 216 fields.
@pytest.mark.parametrize(("mode", "cost"), [("high", 32400), ("low", 1728), ("none", 0)])
def test_fixed_schedule_costs_on_six_robots(six, mode, cost):
    env = make_env(six, 2, comm_mode=mode)
    steps, n, fields = six.timing.episode_steps, six.robots.count, env.num_fields
    assert {"high": steps * n * n * fields, "low": 8 * n * n * fields, "none": 0}[mode] == cost
    batch = run_episodes(env, heuristic_for(env), [0, 1])
    assert batch.comm_cost.tolist() == [cost, cost]
