"""Pushing's batched contact and drive steps: penalty springs between the robots and the
square payload and between robots, and the unicycle robots' bounded wheel force. The payload's
own step on the floor is the shared :func:`et_core.physics.integrate_payload`; the graph's
pymunk world (``et_core.tasks.pushing.world``) applies these same forces.

All functions are pure tensor code (no Python loops over the batch), so they run on CPU or GPU
unchanged. Conventions: B batch, N robots, SI units.
"""

from __future__ import annotations

import torch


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


def robot_drive(
    yaw: torch.Tensor,
    velocity: torch.Tensor,
    yaw_rate: torch.Tensor,
    contact: torch.Tensor,
    u: torch.Tensor,
    *,
    mass: float,
    inertia: float,
    force_limit: float | torch.Tensor,
    torque_limit: float | torch.Tensor,
    dt: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Wheel force and torque of unicycle robots tracking ``u = [u_v, u_omega]``.

    The wheels push along the heading towards ``u_v`` and across it towards zero lateral speed
    (no side slip), each within ``force_limit`` [N], cancelling the contact force on the robot
    as far as the limit allows (a robot pressed by the payload holds its speed while it can);
    the turning torque tracks ``u_omega`` within ``torque_limit`` [N m]. One function for the
    batched simulator and the pymunk world, so the two drive models cannot drift apart.

    Args:
        yaw: ``(..., N)`` [rad]; velocity: ``(..., N, 2)`` world frame [m/s];
        yaw_rate: ``(..., N)`` [rad/s]; contact: ``(..., N, 2)`` contact force on each robot,
        world frame [N]; u: ``(..., N, 2)`` applied input [m/s, rad/s];
        force_limit, torque_limit: floats or ``(..., N)`` per-robot tensors.

    Returns:
        ``(force (..., N, 2) world frame [N], torque (..., N) [N m])``, the wheels' share only
        (add ``contact`` for the robot's total force).
    """
    heading_x, heading_y = torch.cos(yaw), torch.sin(yaw)
    fwd_speed = velocity[..., 0] * heading_x + velocity[..., 1] * heading_y
    lat_speed = -velocity[..., 0] * heading_y + velocity[..., 1] * heading_x
    contact_fwd = contact[..., 0] * heading_x + contact[..., 1] * heading_y
    contact_lat = -contact[..., 0] * heading_y + contact[..., 1] * heading_x
    gain = mass / dt  # the force that reaches the target speed in one step
    drive_fwd = torch.clamp(gain * (u[..., 0] - fwd_speed) - contact_fwd, -force_limit, force_limit)
    drive_lat = torch.clamp(gain * (0.0 - lat_speed) - contact_lat, -force_limit, force_limit)
    force = torch.stack(
        [
            drive_fwd * heading_x - drive_lat * heading_y,
            drive_fwd * heading_y + drive_lat * heading_x,
        ],
        dim=-1,
    )
    torque = torch.clamp(inertia / dt * (u[..., 1] - yaw_rate), -torque_limit, torque_limit)
    return force, torque


__all__ = ["circle_circle_forces", "circle_square_contact", "robot_drive"]
