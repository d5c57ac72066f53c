"""The server as a broadcaster only (peer-to-peer scenario, issue 30; ``serve_fields:=false``).

It still tracks the mocap poses, freezes each step at the simulator's tick (robot mode: its
timer) and publishes b on ``/et/broadcast``: the payload's broadcast of the paper and the
team's 4 Hz clock. It serves no fields and charges nothing; the agents serve their own
(``et_agent.peer_node``). Without field requests it learns that an agent has its step's
broadcast from the agent's decision (``/et/agent_steps``), so that the broadcast is re-sent
(``server_logic.resend_due``) only to a team that has not decided yet.
"""

from __future__ import annotations

from et_core.names import AGENT_STEPS
from et_interfaces.msg import AgentStep
from et_ros.qos import RELIABLE

from et_server.requests import create_request_services


def field_services(node, serve_fields: bool, callback) -> list:
    """The server's field request services (client-server), or none, following the agents'
    decisions instead (``serve_fields:=false``: peer-to-peer)."""
    if serve_fields:
        return create_request_services(node, node.robot_names, callback)
    return follow_decisions(node)


def follow_decisions(node) -> list:
    """Count an agent's decision of step k as its request of step k (``node``: the server);
    returns the request services it creates: none."""

    def on_step(msg: AgentStep) -> None:
        if msg.episode == node.logic.episode:
            node.logic.answered.add((int(msg.agent), int(msg.step)))

    node.create_subscription(AgentStep, AGENT_STEPS, on_step, RELIABLE)
    return []
