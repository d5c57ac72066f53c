"""Batched multi-agent environment with event-triggered communication.

Every task's env (``et_core/tasks/<task>/env.py``) derives from :class:`TaskEnv`.
Scenario contract (after VMAS): a task implements ``_reset_physics(seeds)``, ``_advance(u)`` (one
control period of dynamics), ``broadcast()``, ``agent_fields()`` and ``payload_position()``; this
base class builds observations, applies eqs. (2)-(4), computes the reward (5), E (9) and C (10).

Actions are ``(B, N, A)`` with ``A = 2 + N + L``: ``[u_i (SI units, clamped to the task's bounds),
c_i (N), d_i (L)]``. Observations are ``(B, N, obs_dim)``:
``[b (broadcast), own fields (D), O_i flattened (N * D, -1 where not received)]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from et_core import modes
from et_core.comm import (
    FieldLayout,
    comm_penalty,
    dim_to_field,
    masked_fields,
    receive_mask,
    schedule_mask,
    step_cost,
)
from et_core.config import TaskConfig
from et_core.layout import low_period_steps

__all__ = ["StepResult", "TaskEnv", "with_silent_comm"]


@dataclass
class StepResult:
    """What ``step`` returns."""

    obs: torch.Tensor
    """``(B, N, obs_dim)`` observations for the next step."""
    reward: torch.Tensor
    """``(B, N)`` reward (5) of the step just taken."""
    done: bool
    """True once the episode has run its T steps (all episodes run in lockstep)."""
    state: torch.Tensor
    """``(B, S)`` the critic's state after the step (:meth:`TaskEnv.full_state`), from which
    ``obs`` was built."""


class TaskEnv:
    """B parallel episodes of one task, batch-first ``(B, N, ...)`` tensors."""

    field_layout: FieldLayout
    broadcast_labels: tuple[str, ...]
    control_dim: int = 2

    def __init__(
        self,
        config: TaskConfig,
        batch_size: int,
        comm_mode: str = "event",
        device: torch.device | str = "cpu",
        dtype: torch.dtype = torch.float32,
    ) -> None:
        self.mode = modes.comm_mode(comm_mode)  # a ValueError naming the modes otherwise
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        self.config = config
        self.batch_size = batch_size
        self.comm_mode = comm_mode
        self.device = torch.device(device)
        self.dtype = dtype
        self.num_agents = config.num_agents
        self.num_fields = self.field_layout.num_fields
        self.field_dims = self.field_layout.num_dims
        self._dim_to_field = dim_to_field(self.field_layout, self.device)
        self.low_period_steps = low_period_steps(config)
        self.step_count = 0
        self.penalty_lambda = config.comm.penalty_lambda
        """lambda of eq. (5) in the reward (the config's; a trainer's warm-up may lower it)."""
        self._u_low, self._u_high = self.control_bounds()
        self._u_low = self._u_low.to(self.device, dtype)
        self._u_high = self._u_high.to(self.device, dtype)

    # ---- task interface -------------------------------------------------------------------
    def control_bounds(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``(2,)`` lower and upper bounds of u_i in SI units."""
        raise NotImplementedError

    def _reset_physics(self, seeds: list[int]) -> None:
        raise NotImplementedError

    def _advance(self, u: torch.Tensor) -> None:
        """Integrate one control period with applied inputs ``u (B, N, 2)``."""
        raise NotImplementedError

    def broadcast(self) -> torch.Tensor:
        """``(B, len(broadcast_labels))`` payload signal b sent to every agent."""
        raise NotImplementedError

    def agent_fields(self) -> torch.Tensor:
        """``(B, N, D)`` each agent's own communicated values."""
        raise NotImplementedError

    def payload_position(self) -> torch.Tensor:
        """``(B, 2)`` payload position x [m]."""
        raise NotImplementedError

    def goal(self) -> torch.Tensor:
        """``(B, 2)`` goal x* [m]."""
        raise NotImplementedError

    def applied_input(self, u: torch.Tensor) -> torch.Tensor:
        """The input actually applied (e.g. after an actuator failure); default: ``u``."""
        return u

    def full_state(self) -> torch.Tensor:
        """``(B, S)`` unmasked global state for centralized critics: b, every agent's fields and
        the elapsed fraction of the episode."""
        time_fraction = torch.full(
            (self.batch_size, 1),
            self.step_count / self.config.timing.episode_steps,
            device=self.device,
            dtype=self.dtype,
        )
        broadcast, fields = self.measured_signals()
        return torch.cat([broadcast, fields.flatten(1), time_fraction], dim=1)

    def measured_signals(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``(b (B, len(broadcast_labels)), fields (B, N, D))`` as the agents measure them:
        the true ones unless a task models measurement (pushing's noise and latency)."""
        return self.broadcast(), self.agent_fields()

    # ---- sizes ----------------------------------------------------------------------------
    @property
    def action_dim(self) -> int:
        return self.control_dim + self.num_agents + self.num_fields

    @property
    def obs_dim(self) -> int:
        return len(self.broadcast_labels) + self.field_dims * (1 + self.num_agents)

    @property
    def held_mask_shape(self) -> tuple[int, int, int]:
        """``(N, N, L)``: one episode's receive mask."""
        return (self.num_agents, self.num_agents, self.num_fields)

    @property
    def state_dim(self) -> int:
        return len(self.broadcast_labels) + self.field_dims * self.num_agents + 1

    # ---- contract -------------------------------------------------------------------------
    def reset(self, seeds: list[int] | np.ndarray | torch.Tensor) -> torch.Tensor:
        """Start B episodes, one per seed; returns the ``(B, N, obs_dim)`` first observations."""
        seeds = [int(s) for s in (seeds.tolist() if hasattr(seeds, "tolist") else seeds)]
        if len(seeds) != self.batch_size:
            raise ValueError(f"need {self.batch_size} seeds, got {len(seeds)}")
        self.step_count = 0
        self.last_input = torch.zeros(
            self.batch_size, self.num_agents, 2, device=self.device, dtype=self.dtype
        )
        self._reset_physics(seeds)
        self.requested_mask = self._mask_for_step(0, None)
        self.held_mask = self._deliver(self.requested_mask, 0)
        self.episode_performance = torch.zeros(
            self.batch_size, device=self.device, dtype=self.dtype
        )
        self.episode_comm_cost = torch.zeros(self.batch_size, device=self.device, dtype=torch.long)
        return self.observe()

    def _mask_for_step(self, step: int, actions: torch.Tensor | None) -> torch.Tensor:
        if self.mode.learned and actions is not None:
            c, d = self.split_comm(actions)
            return receive_mask(c, d)
        return schedule_mask(
            self.comm_mode,
            step,
            self.batch_size,
            self.num_agents,
            self.num_fields,
            self.low_period_steps,
            self.device,
        )

    def _deliver(self, requested: torch.Tensor, step: int) -> torch.Tensor:
        """``(B, N, N, L)`` what arrives of the ``requested`` fields at control ``step``;
        a task that loses answers drops some. Default: everything."""
        return requested

    def split_comm(self, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``c (B, N, N)`` and ``d (B, N, L)`` of an action tensor."""
        c = actions[..., self.control_dim : self.control_dim + self.num_agents]
        d = actions[..., self.control_dim + self.num_agents :]
        return c, d

    def clamp_control(self, u: torch.Tensor) -> torch.Tensor:
        """Clamp ``u (..., 2)`` to the task's input bounds."""
        return torch.maximum(torch.minimum(u, self._u_high), self._u_low)

    def observe(self) -> torch.Tensor:
        """``(B, N, obs_dim)`` observations built with the held receive mask."""
        return self.observation_from_state(self.full_state(), self.held_mask)

    def observation_from_state(self, state: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Every agent's observation from the critic's state and the receive mask.

        ``state (M, S)`` (:meth:`full_state`), ``mask (M, N, N, L)`` -> ``(M, N, obs_dim)``:
        ``[b, own fields, O_i (eq. 4)]``. The one way observations are built, so a replay
        buffer can store ``(state, mask)`` (a third of the bytes) and rebuild them exactly."""
        n, dims = self.num_agents, self.field_dims
        num_broadcast = len(self.broadcast_labels)
        b = state[:, :num_broadcast]
        fields = state[:, num_broadcast : num_broadcast + n * dims].reshape(-1, n, dims)
        held = masked_fields(fields, mask, self._dim_to_field)
        return torch.cat([b.unsqueeze(1).expand(-1, n, -1), fields, held.flatten(2)], dim=-1)

    def step(self, actions: torch.Tensor) -> StepResult:
        """Apply ``actions (B, N, A)`` for one control period."""
        if actions.shape != (self.batch_size, self.num_agents, self.action_dim):
            raise ValueError(
                f"actions must have shape {(self.batch_size, self.num_agents, self.action_dim)}, "
                f"got {tuple(actions.shape)}"
            )
        if self.step_count >= self.config.timing.episode_steps:
            raise RuntimeError("episode is over: call reset()")
        actions = actions.to(self.device, self.dtype)
        u = self.applied_input(self.clamp_control(actions[..., : self.control_dim]))
        self._advance(u)
        self.last_input = u
        # C counts the fields received for the observation of the step just taken (eq. 10's
        # zeta): an answer lost on the way is not charged (issue 9), as the graph's server
        # charges only what it returns. Its request still costs in the reward (eq. 5 prices
        # the communication inputs c, d).
        self.episode_comm_cost += step_cost(self.held_mask)
        self.step_count += 1
        distance = torch.linalg.vector_norm(self.goal() - self.payload_position(), dim=-1)
        self.episode_performance -= distance
        reward = -distance.unsqueeze(1).expand(-1, self.num_agents)
        if self.mode.learned:
            c, d = self.split_comm(actions)
            reward = reward - self.penalty_lambda * comm_penalty(c, d).to(self.dtype)
        self.requested_mask = self._mask_for_step(self.step_count, actions)
        self.held_mask = self._deliver(self.requested_mask, self.step_count)
        done = self.step_count >= self.config.timing.episode_steps
        state = self.full_state()
        obs = self.observation_from_state(state, self.held_mask)
        return StepResult(obs=obs, reward=reward, done=done, state=state)

    def final_distance(self) -> torch.Tensor:
        """``(B,)`` distance of the payload to its goal now [m]."""
        return torch.linalg.vector_norm(self.goal() - self.payload_position(), dim=-1)

    def success(self) -> torch.Tensor:
        """``(B,)`` bool: payload within the success radius of the goal now."""
        return self.final_distance() <= self.config.success_radius_m


def with_silent_comm(env: TaskEnv, u: torch.Tensor) -> torch.Tensor:
    """``(B, N, A)`` actions of the control inputs ``u (B, N, 2)`` that request nothing
    (c = d = -1): what the scripted heuristics send."""
    comm = -torch.ones(
        env.batch_size,
        env.num_agents,
        env.num_agents + env.num_fields,
        device=env.device,
        dtype=env.dtype,
    )
    return torch.cat([u, comm], dim=-1)
