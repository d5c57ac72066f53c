"""Transport's scripted controller: shows the task is solvable before anything is learned.

It reads the simulator's true state (privileged, no communication) and requests nothing
(c = d = -1), so its communication cost is whatever the env's fixed schedule gives.
"""

from __future__ import annotations

import torch

from et_core.tasks.base import with_silent_comm
from et_core.tasks.transport.env import TransportEnv


def transport_heuristic(
    env: TransportEnv, stiffness: float = 10.0, damping: float = 5.0
) -> torch.Tensor:
    """PD force control of the payload shared equally by the agents, plus friction feed-forward.

    Every agent applies the same world force, so the net torque about the centre is zero for
    evenly spaced attachments. Returns ``(B, N, A)`` actions.
    """
    cfg = env.config
    error = env.goal() - env.payload_position()
    desired = cfg.payload.mass_kg * (stiffness * error - damping * env.velocity)
    norm = torch.linalg.vector_norm(desired, dim=-1, keepdim=True)
    friction = cfg.payload.friction_coefficient * cfg.payload.mass_kg * cfg.gravity_mps2
    # Feed-forward the Coulomb friction along the desired direction, faded out near the goal.
    fade = torch.clamp(torch.linalg.vector_norm(error, dim=-1, keepdim=True) / 0.05, max=1.0)
    total = desired + desired / torch.clamp(norm, min=1e-9) * friction * fade
    u = (total / env.num_agents).unsqueeze(1).expand(-1, env.num_agents, -1)
    return with_silent_comm(env, env.clamp_control(u))


__all__ = ["transport_heuristic"]
