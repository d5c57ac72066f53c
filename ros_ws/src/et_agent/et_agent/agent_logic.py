"""One agent's control loop, free of ROS: broadcast in, field request, command out.

Per control step k: :meth:`AgentLogic.request_for` says which agents and fields to ask the
server for (the communication inputs chosen at step k-1 in event mode, or the fixed schedule),
then :meth:`AgentLogic.decide` builds ``O_i(k)`` exactly as the batched simulator does, runs
the actor and keeps ``c_i(k), d_i(k)`` for step k+1. Fields not answered count as not received.

:class:`StepCycle` is the request/answer protocol around it: one step decided at a time, a
re-sent broadcast answered with the same decision, a newer broadcast ending the pending step
without its answer, and the answer budget counted from the broadcast's arrival.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

import numpy as np
from et_core.config import TaskConfig
from et_core.layout import (
    MASKED_VALUE,
    FieldLayout,
    assemble_observation,
    low_period_steps,
    schedule_on,
)
from et_core.modes import comm_mode


@dataclass
class Decision:
    """An agent's output for one step."""

    u: np.ndarray
    """``(2,)`` command in SI units, clamped to the trained bounds."""
    c: np.ndarray
    """``(N,)`` communication input over agents."""
    d: np.ndarray
    """``(L,)`` communication input over fields."""
    observation: np.ndarray
    """``(obs_dim,)`` the O_i it was computed from."""


class AgentLogic:
    """Agent ``index`` of a team, acting with a loaded policy."""

    def __init__(self, index: int, config: TaskConfig, policy, layout: FieldLayout) -> None:
        """``policy``: anything with ``comm_mode``, ``metadata`` and ``act_agent`` (the numpy
        ``et_core.runtime.RuntimePolicy`` on a robot, ``et_core.policy.LoadedPolicy`` offline)."""
        n = config.num_agents
        if not 0 <= index < n:
            raise ValueError(f"agent index {index} outside 0..{n - 1}")
        self.index, self.config, self.policy, self.layout = index, config, policy, layout
        self.mode = policy.comm_mode
        self.low = np.asarray(policy.metadata["control_low"], dtype=float)
        self.high = np.asarray(policy.metadata["control_high"], dtype=float)
        self.low_period_steps = low_period_steps(config)
        self.reset()

    def reset(self) -> None:
        """New episode: nothing chosen yet, so nothing is requested at step 0 in event mode."""
        n, num_fields = self.config.num_agents, self.layout.num_fields
        self.next_agents = np.zeros(n, dtype=bool)
        self.next_fields = np.zeros(num_fields, dtype=bool)

    def request_for(self, step: int) -> tuple[np.ndarray, np.ndarray]:
        """``(agent_mask (N,), field_mask (L,))`` to request for control step ``step``."""
        n, num_fields = self.config.num_agents, self.layout.num_fields
        if comm_mode(self.mode).learned:
            if step == 0:
                self.reset()
            return self.next_agents.copy(), self.next_fields.copy()
        on = schedule_on(self.mode, step, self.low_period_steps)
        return np.full(n, on), np.full(num_fields, on)

    def decide(
        self,
        broadcast: np.ndarray,
        own_fields: np.ndarray,
        others: np.ndarray,
        received: np.ndarray,
    ) -> Decision:
        """Act on step k's data: ``others (N, D)``, ``received (N, L)`` bool."""
        obs = assemble_observation(broadcast, own_fields, others, received, self.layout)
        u, c, d = self.policy.act_agent(self.index, obs)
        u = np.clip(u, self.low, self.high)
        self.next_agents, self.next_fields = c > 0, d > 0
        return Decision(u=u, c=c, d=d, observation=obs)


# ---- the request/answer protocol ---------------------------------------------------------
class BroadcastKind(Enum):
    """What a broadcast is to an agent (:meth:`StepCycle.classify`)."""

    DECIDED = "decided"
    """The step it decided last: the simulator still waits, send the same decision again."""
    DECIDING = "deciding"
    """The step it is deciding (re-sent by the server): nothing to do."""
    NEW = "new"
    """A step it has not seen: request its fields."""


@dataclass
class PendingStep:
    """The step being decided: its broadcast, the field request and, once sent, its answer."""

    episode: int
    step: int
    received_at_s: float
    """Steady-clock time the broadcast arrived [s]: the answer budget counts from here."""
    agent_mask: np.ndarray
    """``(N,)`` bool: the agents whose fields are requested (w_i)."""
    field_mask: np.ndarray
    """``(L,)`` bool: the fields requested (z_i)."""
    broadcast: Any = None
    """The node's broadcast message (opaque here)."""
    request: Any = None
    """The node's request message (opaque here)."""
    future: Any = None
    """The service call's future once sent (None while the field server is not available)."""

    @property
    def key(self) -> tuple[int, int]:
        """``(episode, step)`` of the broadcast."""
        return (self.episode, self.step)

    def requested_count(self) -> int:
        """Fields requested: ``|w_i| * |z_i|``."""
        return int(self.agent_mask.sum() * self.field_mask.sum())


@dataclass
class Answer:
    """A server answer, decoded (what :meth:`AgentLogic.decide` needs)."""

    others: np.ndarray
    """``(N, D)`` the received fields, -1 where not received."""
    received: np.ndarray
    """``(N, L)`` bool."""
    own: np.ndarray | None
    """``(D,)`` this agent's own fields as the server measured them (None: not answered)."""
    error: str | None = None
    """Why the server rejected the request (None: accepted)."""

    @classmethod
    def none(cls, num_agents: int, num_dims: int, num_fields: int) -> Answer:
        """Nothing received (no answer within the budget, or a rejected request)."""
        return cls(
            np.full((num_agents, num_dims), MASKED_VALUE),
            np.zeros((num_agents, num_fields), dtype=bool),
            None,
        )

    @classmethod
    def decode(
        cls,
        accepted: bool,
        values: Any,
        received: Any,
        own_values: Any,
        error: str,
        shape: tuple[int, int, int],
    ) -> Answer:
        """From the service response's fields; ``shape = (N, D, L)``."""
        n, d, num_fields = shape
        if not accepted:
            return replace(cls.none(n, d, num_fields), error=error)
        return cls(
            np.asarray(values, dtype=float).reshape(n, d),
            np.asarray(received, dtype=bool).reshape(n, num_fields),
            np.asarray(own_values, dtype=float),
        )

    def missed_fields(self, pending: PendingStep) -> int:
        """Requested fields that did not arrive (lost, rejected or late)."""
        requested = pending.agent_mask[:, None] & pending.field_mask[None, :]
        return max(int(requested.sum() - self.received.sum()), 0)


class StepCycle:
    """One agent's request/answer cycle: at most one step pending at a time."""

    def __init__(self, budget_s: float) -> None:
        """``budget_s``: how long an answer is waited for, from the broadcast's arrival [s]."""
        self.budget_s = budget_s
        self.pending: PendingStep | None = None
        self.last_decided: tuple[int, int] | None = None

    def classify(self, episode: int, step: int) -> BroadcastKind:
        key = (episode, step)
        if key == self.last_decided:
            return BroadcastKind.DECIDED
        if self.pending is not None and key == self.pending.key:
            return BroadcastKind.DECIDING
        return BroadcastKind.NEW

    def start(self, pending: PendingStep) -> None:
        """Begin deciding ``pending`` (the previous pending step must have been taken)."""
        if self.pending is not None:
            raise RuntimeError(f"step {self.pending.key} is still pending")
        self.pending = pending

    def overdue(self, now_s: float) -> bool:
        """The pending step's answer budget has run out at ``now_s``."""
        return self.pending is not None and now_s - self.pending.received_at_s > self.budget_s

    def is_pending(self, broadcast: Any) -> bool:
        """``broadcast`` is the pending step's (an answer to anything else is too late)."""
        return self.pending is not None and self.pending.broadcast is broadcast

    def take(self) -> PendingStep:
        """End the pending step (it is being decided now) and return it."""
        pending, self.pending = self.pending, None
        if pending is None:
            raise RuntimeError("no step is pending")
        self.last_decided = pending.key
        return pending
