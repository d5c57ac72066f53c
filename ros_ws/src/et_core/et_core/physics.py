"""Batched rigid-body steps shared by the tasks: payload friction and penalty contacts.

All functions are pure tensor code (no Python loops over the batch), so they run on CPU or GPU
unchanged. Conventions: B batch, N robots, SI units.
"""

from __future__ import annotations

import math

import torch


def integrate_payload(
    position: torch.Tensor,
    velocity: torch.Tensor,
    yaw: torch.Tensor,
    yaw_rate: torch.Tensor,
    force: torch.Tensor,
    torque: torch.Tensor,
    *,
    mass: float,
    inertia: float,
    friction_coefficient: float,
    rotational_friction: float,
    gravity: float,
    dt: float,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """One semi-implicit Euler step of the payload on the floor.

    Args:
        position, velocity: ``(B, 2)`` [m], [m/s].
        yaw, yaw_rate: ``(B,)`` [rad], [rad/s].
        force: ``(B, 2)`` external force [N]; torque: ``(B,)`` external torque [N m].

    Translational friction is Coulomb, mu * m * g against the motion; its impulse within one
    step is capped at what stops the payload, so friction never reverses a velocity (and a
    payload pushed less than the static limit stays at rest). Rotational friction is viscous,
    -c * omega, integrated exactly for a torque held constant over the step:
    omega' = omega_inf + (omega - omega_inf) exp(-c dt / I) with omega_inf = torque / c,
    which is stable for any c dt / I (explicit Euler would need c dt / I < 2).
    """
    v_pred = velocity + force * (dt / mass)
    speed = torch.linalg.vector_norm(v_pred, dim=-1, keepdim=True)
    slowed = torch.clamp(speed - friction_coefficient * gravity * dt, min=0.0)
    velocity = v_pred * (slowed / torch.clamp(speed, min=1e-12))
    if rotational_friction > 0:
        decay = math.exp(-rotational_friction * dt / inertia)
        steady = torque / rotational_friction
        yaw_rate = steady + (yaw_rate - steady) * decay
    else:
        yaw_rate = yaw_rate + torque * (dt / inertia)
    return position + velocity * dt, velocity, yaw + yaw_rate * dt, yaw_rate


def circle_square_contact(
    rel_x: torch.Tensor,
    rel_y: torch.Tensor,
    half_side: float,
    radius: float,
    stiffness: float,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Penalty-spring contact between circles and a square, in the square's frame.

    Args:
        rel_x, rel_y: ``(B, N)`` circle centres relative to the square's centre, square frame [m].

    Returns:
        ``(fx, fy, torque_on_square)``: the force on each circle [N] (square frame), ``k *
        penetration`` along the contact normal, and the torque it exerts back on the square
        about its centre [N m] (the reaction acts along the same line through the centre).
    """
    cx = torch.clamp(rel_x, -half_side, half_side)
    cy = torch.clamp(rel_y, -half_side, half_side)
    dx, dy = rel_x - cx, rel_y - cy
    dist = torch.sqrt(dx * dx + dy * dy)
    outside = dist > 1e-9
    # A centre inside the square is pushed out through the nearest edge.
    depth_x = half_side - rel_x.abs()
    depth_y = half_side - rel_y.abs()
    through_x = depth_x < depth_y
    sign_x = torch.where(rel_x >= 0, 1.0, -1.0).to(rel_x.dtype)
    sign_y = torch.where(rel_y >= 0, 1.0, -1.0).to(rel_y.dtype)
    safe = torch.clamp(dist, min=1e-9)
    nx = torch.where(outside, dx / safe, torch.where(through_x, sign_x, 0.0))
    ny = torch.where(outside, dy / safe, torch.where(through_x, 0.0, sign_y))
    penetration = torch.where(outside, radius - dist, radius + torch.minimum(depth_x, depth_y))
    magnitude = stiffness * torch.clamp(penetration, min=0.0)
    fx, fy = magnitude * nx, magnitude * ny
    torque_on_square = -(rel_x * fy - rel_y * fx)
    return fx, fy, torque_on_square


def circle_circle_forces(pos: torch.Tensor, radius: float, stiffness: float) -> torch.Tensor:
    """``(B, N, 2)`` total penalty-spring force on each of N equal circles from the others [N].

    Args:
        pos: ``(B, N, 2)`` circle centres [m].
    """
    delta = pos.unsqueeze(2) - pos.unsqueeze(1)  # (B, N, N, 2): i minus j
    dist = torch.linalg.vector_norm(delta, dim=-1, keepdim=True)
    penetration = torch.clamp(2 * radius - dist, min=0.0)
    n = pos.shape[1]
    not_self = ~torch.eye(n, dtype=torch.bool, device=pos.device).unsqueeze(-1)
    push = torch.where(not_self, stiffness * penetration / torch.clamp(dist, min=1e-9), 0.0)
    return (push * delta).sum(dim=2)
