"""Event-triggered communication, eqs. (2)-(4) and the cost (10) of the paper.

Shapes are batch-first: ``B`` episodes, ``N`` agents, ``L`` communicated fields, ``D`` scalar
dimensions of all fields together (a 2-D position is one field of two dimensions).

Timing contract (the same in the batched simulator and in the ROS graph):
the communication inputs ``c_i(k), d_i(k)`` chosen at control step ``k`` decide what agent ``i``
receives for step ``k + 1``: ``o_i^{jl}(k+1) = o_j^{jl}(k+1)`` if ``w_ij(k) z_il(k) = 1`` else ``-1``.
In event mode nothing is received at step 0. The fixed schedules give the receive mask of each
step directly: ``high`` every step, ``low`` at the steps whose start time is a multiple of the
low-rate period (t = 0 included), ``none`` never. The cost C counts every received scalar field
``zeta_i^{jl}(k)`` over the steps ``k = 0 .. T-1`` that an observation is built for, with ``j``
running over all agents, ``i`` included.
"""

from __future__ import annotations

import torch

from et_core.layout import MASKED_VALUE, FieldLayout, schedule_on


def dim_to_field(layout: FieldLayout, device: torch.device | str = "cpu") -> torch.Tensor:
    """``(D,)`` index of the field each scalar dimension belongs to."""
    return torch.tensor(layout.dim_index(), dtype=torch.long, device=device)


def receive_mask(c: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
    """Eqs. (2)-(3): ``(B, N, N, L)`` bool mask ``w_ij * z_il`` from ``c (B, N, N)``, ``d (B, N, L)``."""
    w = c > 0
    z = d > 0
    return w.unsqueeze(-1) & z.unsqueeze(-2)


def schedule_mask(
    mode: str,
    step: int,
    batch: int,
    num_agents: int,
    num_fields: int,
    low_period_steps: int,
    device: torch.device | str = "cpu",
) -> torch.Tensor:
    """Receive mask ``(B, N, N, L)`` of a fixed schedule (``high``, ``low``, ``none``) at ``step``."""
    on = schedule_on(mode, step, low_period_steps)
    shape = (batch, num_agents, num_agents, num_fields)
    return torch.full(shape, on, dtype=torch.bool, device=device)


def masked_fields(
    fields: torch.Tensor, mask: torch.Tensor, dim_to_field: torch.Tensor
) -> torch.Tensor:
    """Eq. (4): what each agent holds of every agent's fields.

    Args:
        fields: ``(B, N, D)`` every agent's own field values ``o_j^{j.}``.
        mask: ``(B, N, N, L)`` bool, ``mask[b, i, j, l]``: agent i receives field l of agent j.
        dim_to_field: ``(D,)`` field index of each dimension.

    Returns:
        ``(B, N, N, D)``: ``out[b, i, j]`` is ``o_i^{j.}``, -1 where not received.
    """
    dim_mask = mask.index_select(-1, dim_to_field)
    return torch.where(
        dim_mask, fields.unsqueeze(1), torch.full_like(dim_mask, MASKED_VALUE, dtype=fields.dtype)
    )


def step_cost(mask: torch.Tensor) -> torch.Tensor:
    """``(B,)`` number of received fields in one step, summed over i, j, l (one term of eq. 10)."""
    return mask.flatten(1).sum(dim=1)


def comm_penalty(c: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
    """``(B, N)`` ``||w_i||_1 + ||z_i||_1`` of eq. (5)."""
    return (c > 0).sum(dim=-1) + (d > 0).sum(dim=-1)
