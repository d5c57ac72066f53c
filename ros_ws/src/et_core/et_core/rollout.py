"""Run whole episodes of a batched env under a policy and collect the paper's metrics."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import torch

from et_core.tasks.base import TaskEnv

Policy = Callable[[torch.Tensor, TaskEnv], torch.Tensor]
"""``(obs (B, N, obs_dim), env) -> actions (B, N, A)``."""


@dataclass
class EpisodeBatch:
    """Per-episode results of one batch, all ``(B,)`` unless noted."""

    seeds: list[int]
    performance: torch.Tensor
    """E of eq. (9): minus the sum over steps of the payload's distance to the goal [m]."""
    comm_cost: torch.Tensor
    """C of eq. (10): received scalar fields over the episode."""
    success: torch.Tensor
    final_distance: torch.Tensor
    """Payload-goal distance after the last step [m]."""
    reward: torch.Tensor
    """Undiscounted episode return summed over agents."""
    payload_path: torch.Tensor | None = None
    """``(B, T + 1, 2)`` payload positions, when recorded."""
    masks: list[torch.Tensor] = field(default_factory=list)
    """Per step, the ``(B, N, N, L)`` receive mask the observation was built with, when recorded."""


@torch.no_grad()
def run_episodes(
    env: TaskEnv, policy: Policy, seeds: Sequence[int], record: bool = False
) -> EpisodeBatch:
    """Run one episode per seed (``len(seeds) == env.batch_size``) to the end."""
    obs = env.reset(list(seeds))
    total_reward = torch.zeros(env.batch_size, device=env.device, dtype=env.dtype)
    path = [env.payload_position().clone()] if record else None
    masks: list[torch.Tensor] = []
    done = False
    while not done:
        if record:
            masks.append(env.held_mask.clone())
        result = env.step(policy(obs, env))
        obs, done = result.obs, result.done
        total_reward += result.reward.sum(dim=1)
        if record:
            path.append(env.payload_position().clone())
    return EpisodeBatch(
        seeds=list(seeds),
        performance=env.episode_performance.clone(),
        comm_cost=env.episode_comm_cost.clone(),
        success=env.success(),
        final_distance=env.final_distance(),
        reward=total_reward,
        payload_path=torch.stack(path, dim=1) if record else None,
        masks=masks,
    )
