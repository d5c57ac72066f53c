"""Pushing's scripted controller: shows the task is solvable before anything is learned.

It reads the simulator's true state (privileged, no communication) and requests nothing
(c = d = -1), so its communication cost is whatever the env's fixed schedule gives.
"""

from __future__ import annotations

import math

import torch

from et_core.geometry import wrap_angle
from et_core.tasks.base import with_silent_comm
from et_core.tasks.pushing.env import PushingEnv


def pushing_heuristic(
    env: PushingEnv,
    lateral_spacing_m: float = 0.17,
    push_lead_m: float = 0.6,
    stop_distance_m: float = 0.05,
    lateral_gain: float = 3.0,
) -> torch.Tensor:
    """Go behind the payload (as seen from the goal), then push through it toward the goal.

    Robot i keeps a lateral slot ``(i - (N-1)/2) * lateral_spacing_m`` across the payload-to-goal
    line. It pushes while it is behind the payload in its slot and stages behind it otherwise;
    it slows down as the payload nears the goal. Returns ``(B, N, A)`` actions.
    """
    cfg = env.config
    robots = cfg.robots
    n = env.num_agents
    # Push along the start -> goal course, turning toward the course line in proportion to the
    # lateral error (steering through a point on the far side of the goal would hardly correct it).
    start = torch.tensor(cfg.episode.payload_position_m, device=env.device, dtype=env.dtype)
    course = env.goal() - start
    course = course / torch.clamp(torch.linalg.vector_norm(course, dim=-1, keepdim=True), min=1e-9)
    to_goal = env.goal() - env.position
    remaining = (to_goal * course).sum(-1, keepdim=True)  # (B, 1) along the course [m]
    aim = course + lateral_gain * (to_goal - remaining * course)
    g = aim / torch.clamp(torch.linalg.vector_norm(aim, dim=-1, keepdim=True), min=1e-9)
    g_perp = torch.stack([-g[:, 1], g[:, 0]], dim=-1)
    slots = (torch.arange(n, device=env.device, dtype=env.dtype) - (n - 1) / 2) * lateral_spacing_m
    rel = env.robot_position - env.position.unsqueeze(1)
    along = (rel * g.unsqueeze(1)).sum(-1)
    lateral = (rel * g_perp.unsqueeze(1)).sum(-1)
    half_diagonal = cfg.payload.side_m / math.sqrt(2)
    # Loose thresholds: a robot pressing on a rotated face sits well inside the nominal offsets.
    behind = along < -0.3 * cfg.payload.side_m
    in_slot = (lateral - slots).abs() < 0.15
    pushing = behind & in_slot
    staging_along = -(half_diagonal + robots.radius_m + 0.1)
    lead = torch.where(
        pushing, torch.full_like(along, push_lead_m), torch.full_like(along, staging_along)
    )
    target = (
        env.position.unsqueeze(1)
        + g.unsqueeze(1) * lead.unsqueeze(-1)
        + g_perp.unsqueeze(1) * slots.view(1, n, 1)
    )
    delta = target - env.robot_position
    heading_error = wrap_angle(torch.atan2(delta[..., 1], delta[..., 0]) - env.robot_yaw)
    omega = torch.clamp(
        2.0 * heading_error, -robots.max_turn_rate_radps, robots.max_turn_rate_radps
    )
    # Slow down over the last 0.5 m; stop once the payload is within stop_distance_m of the goal
    # along the course (pushers cannot pull it back).
    speed_scale = torch.clamp((remaining - stop_distance_m) / 0.5, min=0.0, max=1.0)
    stage_distance = torch.linalg.vector_norm(delta, dim=-1)
    speed = torch.where(
        pushing,
        robots.max_speed_mps * speed_scale,
        torch.clamp(stage_distance, max=robots.max_speed_mps),
    )
    speed = speed * torch.clamp(torch.cos(heading_error), min=0.0)
    u = torch.stack([speed, omega], dim=-1)
    # Close enough: everybody stops rather than re-staging around a payload at rest.
    u = torch.where(remaining.unsqueeze(-1) < stop_distance_m, torch.zeros_like(u), u)
    return with_silent_comm(env, env.clamp_control(u))


__all__ = ["pushing_heuristic"]
