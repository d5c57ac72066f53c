"""One agent's control loop, free of ROS: broadcast in, field request, command out.

Per control step k: :meth:`AgentLogic.request_for` says which agents and fields to ask the
server for (the communication inputs chosen at step k-1 in event mode, or the fixed schedule),
then :meth:`AgentLogic.decide` builds ``O_i(k)`` exactly as the batched simulator does, runs
the actor and keeps ``c_i(k), d_i(k)`` for step k+1. Fields not answered count as not received.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from et_core.config import TaskConfig
from et_core.layout import FieldLayout, assemble_observation, low_period_steps, schedule_on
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
