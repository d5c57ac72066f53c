"""The payload's rigid-body step on the floor, shared by the tasks (Coulomb and viscous
friction); pushing's contacts and drive law are in :mod:`et_core.tasks.pushing.physics`.

Pure tensor code (no Python loops over the batch), so it runs on CPU or GPU unchanged.
Conventions: B batch, SI units.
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
    mass: float | torch.Tensor,
    inertia: float | torch.Tensor,
    friction_coefficient: float | torch.Tensor,
    rotational_friction: float | torch.Tensor,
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

    The coefficients are floats, or per-episode tensors (domain randomization): ``mass`` and
    ``friction_coefficient`` ``(B, 1)``, ``inertia`` and ``rotational_friction`` ``(B,)``; a
    tensor ``rotational_friction`` must be > 0 everywhere.
    """
    v_pred = velocity + force * (dt / mass)
    speed = torch.linalg.vector_norm(v_pred, dim=-1, keepdim=True)
    slowed = torch.clamp(speed - friction_coefficient * gravity * dt, min=0.0)
    velocity = v_pred * (slowed / torch.clamp(speed, min=1e-12))
    if isinstance(rotational_friction, torch.Tensor):
        decay = torch.exp(-rotational_friction * dt / inertia)
        steady = torque / rotational_friction
        yaw_rate = steady + (yaw_rate - steady) * decay
    elif rotational_friction > 0:
        decay = math.exp(-rotational_friction * dt / inertia)
        steady = torque / rotational_friction
        yaw_rate = steady + (yaw_rate - steady) * decay
    else:
        yaw_rate = yaw_rate + torque * (dt / inertia)
    return position + velocity * dt, velocity, yaw + yaw_rate * dt, yaw_rate


__all__ = ["integrate_payload"]
