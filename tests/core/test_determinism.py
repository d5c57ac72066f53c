"""Same seed, same episode, whatever the batch size or the episode's place in the batch."""

from __future__ import annotations

import torch
from et_core.rollout import run_episodes
from et_core.tasks import heuristic_for, make_env


def _random_policy(seed: int):
    generator = torch.Generator().manual_seed(seed)

    def policy(obs, env):
        # The same random actions for every env index: depends only on the step.
        row = torch.rand(1, env.num_agents, env.action_dim, generator=generator) * 2 - 1
        return row.expand(env.batch_size, -1, -1)

    return policy


def test_same_seed_same_episode(pushing):
    runs = []
    for _ in range(2):
        env = make_env(pushing, 4, comm_mode="event")
        runs.append(run_episodes(env, _random_policy(7), [11, 12, 13, 14], record=True))
    assert torch.equal(runs[0].payload_path, runs[1].payload_path)
    assert torch.equal(runs[0].comm_cost, runs[1].comm_cost)


def test_episode_is_independent_of_batch_size_and_index(pushing, transport):
    for config in (pushing, transport):
        alone = run_episodes(
            make_env(config, 1, comm_mode="event"), _random_policy(3), [42], record=True
        )
        seeds = [100, 101, 102, 42, 103, 104, 105]
        batch = run_episodes(
            make_env(config, len(seeds), comm_mode="event"), _random_policy(3), seeds, record=True
        )
        assert torch.allclose(alone.payload_path[0], batch.payload_path[3], atol=1e-6, rtol=0)
        assert alone.comm_cost[0] == batch.comm_cost[3]


def test_different_seeds_differ(transport):
    env = make_env(transport, 2, comm_mode="none")
    env.reset([1, 2])
    assert not torch.equal(env.goal()[0], env.goal()[1])


def test_heuristics_solve_both_tasks_without_failure():
    from et_core.config import load_task_config

    pushing = load_task_config("pushing", {"failure.enabled": False})
    env = make_env(pushing, 100, comm_mode="none")
    result = run_episodes(env, heuristic_for(env), range(100))
    assert result.success.float().mean() >= 0.9
    transport = load_task_config("transport")
    env = make_env(transport, 100, comm_mode="none")
    result = run_episodes(env, heuristic_for(env), range(100))
    assert result.success.float().mean() >= 0.9


def test_failure_hurts_the_scripted_pusher(pushing):
    # The heuristic does not adapt to robot 1 stopping: the failure makes the task harder.
    env = make_env(pushing, 100, comm_mode="none")
    result = run_episodes(env, heuristic_for(env), range(100))
    assert result.success.float().mean() < 0.6
