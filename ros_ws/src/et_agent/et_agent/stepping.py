"""One agent step's decision from its broadcast and the server's answer, free of ROS (the
node, ``et_agent.agent_node``, hands in the messages it received)."""

from __future__ import annotations

from typing import Any

import numpy as np
from et_core.layout import MASKED_VALUE, FieldLayout

from et_agent.agent_logic import AgentLogic, Answer, Decision


class StepDecider:
    """Decodes an answer (or its absence), keeps the agent's own newest fields, decides."""

    def __init__(self, logic: AgentLogic, num_agents: int, layout: FieldLayout) -> None:
        self.logic = logic
        self.shape = (num_agents, layout.num_dims, layout.num_fields)
        self.last_own = np.full(layout.num_dims, MASKED_VALUE)
        """The agent's own fields from its newest answer (masked before the first)."""

    def decode(self, answer: Any | None) -> Answer:
        """``answer``: the server's response (``accepted``, ``values``, ``received``,
        ``own_values``, ``error``), None if none came within the budget."""
        if answer is None:
            return Answer.none(*self.shape)
        if isinstance(answer, Answer):
            return answer  # peer-to-peer: merged from the peers' answers (et_agent.peer_node)
        return Answer.decode(
            answer.accepted,
            answer.values,
            answer.received,
            answer.own_values,
            answer.error,
            self.shape,
        )

    def decide(self, broadcast_values, decoded: Answer) -> Decision:
        if decoded.own is not None:
            self.last_own = decoded.own
        return self.logic.decide(
            np.asarray(broadcast_values), self.last_own, decoded.others, decoded.received
        )
