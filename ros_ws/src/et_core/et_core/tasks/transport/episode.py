"""Transport's per-episode draws and attachment geometry, written once for the batched env,
the graph's world and its snapshot builder (numpy and math only: the robot profile has no
torch)."""

from __future__ import annotations

import math

from et_core.seeding import episode_generator
from et_core.tasks.transport.config import TransportConfig


def draw_episode(config: TransportConfig, seed: int) -> tuple[tuple[float, float], float]:
    """``(goal (x, y) [m], initial yaw [rad])`` of episode ``seed``; the payload starts at the
    origin at rest."""
    episode = config.episode
    rng = episode_generator(seed, stream=1)
    goal = rng.uniform(-episode.goal_half_width_m, episode.goal_half_width_m, size=2)
    yaw = rng.uniform(-episode.initial_yaw_half_range_rad, episode.initial_yaw_half_range_rad)
    return (float(goal[0]), float(goal[1])), float(yaw)


def attachment_points(num_agents: int, side_m: float) -> list[tuple[float, float]]:
    """``N`` attachment points in the payload frame [m]: rays at angles 2*pi*k/N from the
    centre, cut at the square's edge (N = 4 gives the four edge midpoints)."""
    half = side_m / 2
    points = []
    for k in range(num_agents):
        angle = 2 * math.pi * k / num_agents
        c, s = math.cos(angle), math.sin(angle)
        scale = half / max(abs(c), abs(s))
        points.append((scale * c, scale * s))
    return points


__all__ = ["attachment_points", "draw_episode"]
