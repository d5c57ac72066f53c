"""Domain randomization (issue 9): validated keys, per-seed draws, every quantity really varies."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from et_core.config import ConfigError, config_to_dict, load_task_config
from et_core.tasks import make_env
from et_core.tasks.pushing.randomization import (
    NO_FAILURE,
    answer_losses,
    draw_episode,
    pose_noise,
    world_randomization_only,
)

SEEDS = range(2_000_000_000, 2_000_000_400)  # not evaluation or validation seeds


@pytest.fixture
def dr():
    return load_task_config("pushing-dr")


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("failure_probabilities", [0.5, 0.5], "needs 4 entries"),
        ("failure_probabilities", [0.5, 0.5, 0.5, -0.5], "probabilities >= 0 summing to 1"),
        ("failure_time_range_s", [5.0], "must be [low, high]"),
        ("failure_time_range_s", [15.0, 2.0], "low must not exceed high"),
        ("failure_time_range_s", [-1.0, 2.0], "low must be >= 0.0"),
        ("goal_offset_m", [0.5, -0.1], "half widths >= 0"),
        ("payload_mass_scale", [0.0, 1.0], "low must be >= 0.001"),
        ("payload_friction_scale", [1.2, 0.8], "low must not exceed high"),
        ("drive_force_scale", [0.8, float("inf")], "must be finite"),
        ("robot_position_jitter_m", -0.01, "must be a finite number >= 0"),
        ("robot_yaw_jitter_rad", float("nan"), "must be a finite number >= 0"),
        ("pose_noise_m", -1.0, "must be a finite number >= 0"),
        ("pose_noise_rad", -1.0, "must be a finite number >= 0"),
        ("pose_noise_scale", [-0.5, 1.0], "low must be >= 0.0"),
        ("pose_noise_scale", [1.0], "must have 2 entries"),
        ("pose_latency_steps", [2, 1], "low must not exceed high"),
        ("pose_latency_steps", [0, 20], "at most 8 steps"),
        ("pose_latency_steps", [0.5, 1], "must be an integer"),
        ("answer_loss_probability", 1.0, "must be in [0, 1)"),
        ("answer_loss_probability", "often", "must be a number"),
    ],
)
def test_every_randomization_key_is_validated_by_name(key, value, message):
    with pytest.raises(ConfigError) as error:
        load_task_config("pushing-dr", {f"randomization.{key}": value})
    assert f"randomization.{key}" in str(error.value)
    assert message in str(error.value)


def test_unknown_randomization_key_is_named():
    with pytest.raises(ConfigError, match=r"randomization\.pose_noise: unknown key"):
        from et_core.config import config_from_dict

        data = config_to_dict(load_task_config("pushing"))
        data["randomization"]["pose_noise"] = 0.1
        config_from_dict(data)


def test_dr_config_is_the_paper_setting_plus_its_randomization(pushing, dr):
    assert dataclasses.replace(dr, randomization=pushing.randomization) == pushing
    assert pushing.randomization == type(pushing.randomization)()  # all off in the paper's
    assert dr.randomization.failure_probabilities == (0.3, 0.3, 0.3, 0.1)


def test_the_paper_setting_draws_nothing(pushing):
    for seed in SEEDS[:20]:
        draw = draw_episode(pushing, seed)
        assert draw.failed_robot == pushing.failure.robot and draw.failure_step == 20
        assert draw.goal_m == tuple(pushing.episode.goal_m)
        assert draw.payload_mass_scale == draw.payload_friction_scale == 1.0
        assert draw.drive_force_scale == (1.0, 1.0, 1.0)
        assert draw.robot_positions_m == tuple(map(tuple, pushing.robots.initial_positions_m))
        assert draw.latency_steps == 0
    env = make_env(pushing, 2)
    env.reset([0, 1])
    # Floats, not tensors: the paper's setting integrates exactly as before randomization.
    assert isinstance(env._payload_mass, float) and isinstance(env._drive_force, float)
    assert not env._measuring and not env._loses_answers


def test_each_randomized_quantity_varies_within_its_range(dr):
    r = dr.randomization
    draws = [draw_episode(dr, seed) for seed in SEEDS]
    failed = np.array([d.failed_robot for d in draws])
    # Each robot fails in about 30% of episodes, none in about 10% (400 draws: +-4.6% at 2 sigma).
    for robot, p in zip((0, 1, 2, NO_FAILURE), r.failure_probabilities):
        assert abs(np.mean(failed == robot) - p) < 0.07
    steps = np.array([d.failure_step for d in draws])
    assert steps.min() >= 8 and steps.max() <= 60 and len(set(steps)) > 30  # 2 s .. 15 s
    goals = np.array([d.goal_m for d in draws])
    assert np.all(np.abs(goals - np.array(dr.episode.goal_m)) <= np.array(r.goal_offset_m))
    assert goals[:, 0].std() > 0.2 and goals[:, 1].std() > 0.2
    for name, values in (
        ("payload_mass_scale", [d.payload_mass_scale for d in draws]),
        ("payload_friction_scale", [d.payload_friction_scale for d in draws]),
        ("drive_force_scale", [v for d in draws for v in d.drive_force_scale]),
    ):
        low, high = getattr(r, name)
        assert low <= min(values) and max(values) <= high, name
        assert np.std(values) > (high - low) / 5, name  # uniform: std = range / sqrt(12)
    drives = np.array([d.drive_force_scale for d in draws])
    assert not np.allclose(drives[:, 0], drives[:, 1])  # drawn per robot
    starts = np.array([d.robot_positions_m for d in draws]) - np.array(
        dr.robots.initial_positions_m
    )
    assert np.abs(starts).max() <= r.robot_position_jitter_m and starts.std() > 0.01
    yaws = np.array([d.robot_yaws_rad for d in draws])
    assert np.abs(yaws).max() <= r.robot_yaw_jitter_rad and yaws.std() > 0.03
    assert {d.latency_steps for d in draws} == {0, 1}
    noise = np.stack([pose_noise(dr, seed) for seed in SEEDS[:50]])
    assert noise[..., :2].std() == pytest.approx(r.pose_noise_m, rel=0.05)
    assert noise[..., 2].std() == pytest.approx(r.pose_noise_rad, rel=0.05)
    # With a noise level drawn per episode, the standard deviations are the configured ones
    # times a scale from pose_noise_scale: the scales spread over the range, and the yaw shares
    # the position's.
    low, high = 0.0, 1.0
    levels = load_task_config("pushing-dr", {"randomization.pose_noise_scale": [low, high]})
    noise = np.stack([pose_noise(levels, seed) for seed in SEEDS[:200]])
    scales = noise[..., :2].std(axis=(1, 2, 3)) / r.pose_noise_m
    assert low - 0.02 <= scales.min() < low + 0.1 and high - 0.1 < scales.max() <= high + 0.05
    assert np.std(scales) > (high - low) / 5
    yaw_scales = noise[..., 2].std(axis=(1, 2)) / r.pose_noise_rad
    assert np.allclose(yaw_scales, scales, rtol=0.15, atol=0.01)
    lost = np.stack([answer_losses(dr, seed, 6) for seed in SEEDS[:50]])
    assert lost.mean() == pytest.approx(r.answer_loss_probability, rel=0.1)


def _rollout(config, seeds, steps=40):
    """Per-step full states of a batch driven by the same per-episode actions."""
    env = make_env(config, len(seeds), comm_mode="event", dtype=torch.float64)
    env.reset(seeds)
    states, costs = [], []
    for k in range(steps):
        # Each episode's actions depend on its own seed and the step only.
        actions = torch.stack(
            [
                torch.from_numpy(
                    np.random.default_rng([seed, k]).uniform(-1, 1, (3, env.action_dim))
                )
                for seed in seeds
            ]
        )
        actions[..., 0] = 0.2
        result = env.step(actions)
        states.append(result.obs.clone())
    costs = env.episode_comm_cost.clone()
    return torch.stack(states, dim=1), costs, env


def test_an_episode_is_the_same_whatever_its_batch(dr):
    seed = SEEDS[7]
    alone, cost_alone, _ = _rollout(dr, [seed])
    among, cost_among, _ = _rollout(dr, [SEEDS[3], SEEDS[11], seed, SEEDS[0]])
    assert torch.equal(alone[0], among[2])
    assert cost_alone[0] == cost_among[2]


def test_failure_of_the_drawn_robot_at_the_drawn_step(dr):
    seeds = list(SEEDS[:64])
    env = make_env(dr, len(seeds), comm_mode="none")
    env.reset(seeds)
    forward = torch.zeros(len(seeds), 3, env.action_dim)
    forward[..., 0] = 0.2
    for _ in range(61):
        env.step(forward)
    for b, draw in enumerate(env.draws):
        applied = env.last_input[b, :, 0]
        for robot in range(3):
            expect = 0.0 if draw.fails_at(robot, 60) else 0.2
            assert applied[robot].item() == pytest.approx(expect, abs=1e-6)


def test_measurements_are_noisy_and_late_but_the_truth_is_not(dr):
    config = load_task_config(
        "pushing-dr",
        {"randomization.pose_latency_steps": [1, 1], "randomization.answer_loss_probability": 0.0},
    )
    env = make_env(config, 8, comm_mode="high", dtype=torch.float64)
    env.reset(list(SEEDS[:8]))
    forward = torch.zeros(8, 3, env.action_dim, dtype=torch.float64)
    forward[..., 0] = 0.2
    before = env.physics_state()
    env.step(forward)
    measured = env.measured_state()
    # One step late: the measured payload is where it was before the step, plus noise.
    error = (measured.robot_position - before.robot_position).abs()
    assert 0 < error.max() < 5 * config.randomization.pose_noise_m
    assert (env.physics_state().robot_position - before.robot_position).norm(dim=-1).min() > 0.03
    # The broadcast agents see is the measured one.
    b = env.full_state()[:, :8]
    assert torch.allclose(b, env.broadcast(measured))
    assert not torch.allclose(b, env.broadcast())


def test_lost_answers_read_masked_and_are_not_charged(dr):
    config = load_task_config(
        "pushing",
        {"randomization.answer_loss_probability": 0.3},
    )
    env = make_env(config, 16, comm_mode="high")
    env.reset(list(SEEDS[:16]))
    actions = torch.zeros(16, 3, env.action_dim)
    for _ in range(10):
        env.step(actions)
    requested, held = env.requested_mask, env.held_mask
    assert requested.all()  # high: everything is requested
    assert (held == requested).float().mean().item() == pytest.approx(0.7, abs=0.05)
    # C counts what arrived: high requests all 3 * 3 * 6 fields per step, the lost ones are
    # not charged (10 steps: the observations of steps 0-9).
    assert torch.all(env.episode_comm_cost < 10 * 54)
    assert env.episode_comm_cost.double().mean().item() == pytest.approx(0.7 * 540, rel=0.06)
    # Exactly the fields held, step by step.
    env.reset(list(SEEDS[:16]))
    charged = 0
    for _ in range(10):
        charged = charged + env.held_mask.flatten(1).sum(1)
        env.step(actions)
    assert torch.equal(env.episode_comm_cost, charged)
    obs = env.observe()
    received = obs[..., 8 + 8 :].reshape(16, 3, 3, 8)
    assert (received == -1.0).any()


def test_training_on_the_dr_config_uses_the_pushing_defaults():
    from et_core.train import build_config, parse_args

    config = build_config(parse_args(["--recipe", "pushing-event-dr", "--out", "/tmp/x"]))
    assert config.task == "pushing-dr" and config.maddpg.exact_request_cost
    assert config.maddpg.batch_size == 256  # the recipe's; the task default would be 4096
    assert config.validate_graph_setting  # selected where it is deployed too (2026-12-21, issue 9)
    with pytest.raises(ValueError, match="unknown task .juggling."):
        from et_core.train import task_defaults

        task_defaults("juggling")


def test_a_fixed_noise_scale_draws_nothing_more(dr):
    """A fixed scale multiplies the same noise (no extra draw), so configs without the range
    keep exactly the noise they were trained with."""
    fixed = load_task_config("pushing-dr", {"randomization.pose_noise_scale": [1.0, 1.0]})
    half = load_task_config("pushing-dr", {"randomization.pose_noise_scale": [0.5, 0.5]})
    for seed in SEEDS[:5]:
        np.testing.assert_array_equal(pose_noise(half, seed), 0.5 * pose_noise(fixed, seed))


def test_world_randomization_only_keeps_the_world_and_drops_the_measurement(dr):
    """The graph's setting: the same failure, physics and starts per seed; the nominal goal;
    exact, immediate poses and no lost answers."""
    world = world_randomization_only(dr)
    for seed in SEEDS[:20]:
        full, only = draw_episode(dr, seed), draw_episode(world, seed)
        assert only.goal_m == tuple(dr.episode.goal_m) and only.latency_steps == 0
        assert dataclasses.replace(full, goal_m=only.goal_m, latency_steps=0) == only
        assert not pose_noise(world, seed).any() and not answer_losses(world, seed, 6).any()
    assert not world.randomization.measurement_randomized


def test_evaluate_graph_setting_of_transport_is_its_own_config(tmp_path):
    """Transport's graph simulates its config as it is (no randomization to strip): the same
    evaluation with and without --graph-setting (issue 30: transport runs in the graph)."""
    from et_core.evaluate import main

    rows = []
    for flag, name in (([], "plain"), (["--graph-setting"], "graph")):
        out = tmp_path / f"{name}.json"
        assert main(["heuristic:transport", "--episodes", "4", "--json", str(out), *flag]) in (
            0,
            None,
        )
        rows.append(out.read_text())
    assert rows[0] == rows[1]
