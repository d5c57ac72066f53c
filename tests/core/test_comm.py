"""Event-triggered masking (eqs. 2-4), the cost C (eq. 10) and the reward (eq. 5), exactly."""

from __future__ import annotations

import pytest
import torch
from et_core.comm import MASKED_VALUE, masked_fields, receive_mask
from et_core.rollout import run_episodes
from et_core.tasks import heuristic_for, make_env


def test_mask_is_outer_product_of_thresholds():
    c = torch.tensor([[[0.5, -0.1, 0.0], [0.0, 0.2, 0.3], [-1.0, -1.0, -1.0]]])
    d = torch.tensor([[[1.0, -1.0], [0.1, 0.1], [1.0, 1.0]]])
    mask = receive_mask(c, d)
    assert mask.shape == (1, 3, 3, 2)
    # c > 0 strictly: 0.0 means "do not communicate".
    expected_w = torch.tensor([[True, False, False], [False, True, True], [False, False, False]])
    expected_z = torch.tensor([[True, False], [True, True], [True, True]])
    assert torch.equal(mask[0], expected_w[:, :, None] & expected_z[:, None, :])


def test_masked_fields_copy_values_or_minus_one():
    fields = torch.arange(1, 13, dtype=torch.float32).view(1, 3, 4)  # 3 agents, D = 4
    dim_to_field = torch.tensor([0, 0, 1, 2])  # field 0 has two dimensions
    mask = torch.zeros(1, 3, 3, 3, dtype=torch.bool)
    mask[0, 0, 2, 0] = True  # agent 0 receives agent 2's field 0
    mask[0, 1, 1, 2] = True  # agent 1 receives its own field 2
    held = masked_fields(fields, mask, dim_to_field)
    expected = torch.full((1, 3, 3, 4), MASKED_VALUE)
    expected[0, 0, 2, :2] = fields[0, 2, :2]
    expected[0, 1, 1, 3] = fields[0, 1, 3]
    assert torch.equal(held, expected)


@pytest.mark.parametrize(("mode", "cost"), [("high", 8100), ("low", 432), ("none", 0)])
def test_fixed_schedule_costs_on_pushing(pushing, mode, cost):
    env = make_env(pushing, 3, comm_mode=mode)
    batch = run_episodes(env, heuristic_for(env), [0, 1, 2])
    assert batch.comm_cost.tolist() == [cost] * 3


def test_low_rate_exchanges_every_five_seconds(pushing):
    env = make_env(pushing, 1, comm_mode="low")
    batch = run_episodes(env, heuristic_for(env), [0], record=True)
    steps = [k for k, mask in enumerate(batch.masks) if mask.any()]
    assert steps == [0, 20, 40, 60, 80, 100, 120, 140]  # t = 0, 5, ..., 35 s
    assert all(batch.masks[k].all() for k in steps)


def test_transport_high_rate_cost(transport):
    env = make_env(transport, 2, comm_mode="high")
    batch = run_episodes(env, heuristic_for(env), [0, 1])
    n, t, fields = 4, 25, 3
    assert batch.comm_cost.tolist() == [n * t * n * fields] * 2


def test_event_inputs_at_step_k_decide_what_is_held_at_k_plus_1(pushing):
    env = make_env(pushing, 2, comm_mode="event")
    obs = env.reset([5, 6])
    n, d_dims, b_dims = env.num_agents, env.field_dims, len(env.broadcast_labels)
    held = obs[..., b_dims + d_dims :].view(2, n, n, d_dims)
    assert torch.all(held == MASKED_VALUE)  # nothing received at step 0
    actions = torch.zeros(2, n, env.action_dim)
    actions[..., 2:] = -1.0
    actions[:, 1, 2 + 0] = 1.0  # agent 1 asks agent 0 ...
    actions[:, 1, 2 + n + 4] = 1.0  # ... for field 4 (u_v)
    actions[:, 2, 2 + 2] = 1.0  # agent 2 asks itself ...
    actions[:, 2, 2 + n + 0] = 1.0  # ... for its position (2 dimensions)
    result = env.step(actions)
    fields = env.agent_fields()
    held = result.obs[..., b_dims + d_dims :].view(2, n, n, d_dims)
    expected = torch.full_like(held, MASKED_VALUE)
    expected[:, 1, 0, 6] = fields[
        :, 0, 6
    ]  # u_v is dimension 6 (position 2, velocity 2, yaw, omega)
    expected[:, 2, 2, 0:2] = fields[:, 2, 0:2]
    assert torch.equal(held, expected)
    # Own fields are always observed, unmasked.
    assert torch.equal(result.obs[..., b_dims : b_dims + d_dims], fields)
    # Reward (5): -||x* - x|| - lambda * (||w_i||_1 + ||z_i||_1).
    distance = env.final_distance()
    lam = pushing.comm.penalty_lambda
    expected_reward = -distance[:, None] - lam * torch.tensor([0.0, 2.0, 2.0])
    assert torch.allclose(result.reward, expected_reward)
    # The cost counts what was held at step 0 (nothing); the step-1 mask counts at the next step.
    assert env.episode_comm_cost.tolist() == [0, 0]
    env.step(torch.full((2, n, env.action_dim), -1.0))
    assert env.episode_comm_cost.tolist() == [2, 2]  # two fields (position is one field)


def test_comm_penalty_only_in_event_mode(pushing):
    env = make_env(pushing, 1, comm_mode="high")
    env.reset([0])
    result = env.step(torch.ones(1, 3, env.action_dim))
    assert torch.allclose(result.reward, -env.final_distance()[:, None].expand(1, 3))


def test_bad_action_shape_is_named(pushing):
    env = make_env(pushing, 2)
    env.reset([0, 1])
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 3, 11\)"):
        env.step(torch.zeros(2, 3, 5))
