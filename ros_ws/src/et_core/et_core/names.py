"""Names of the graph's endpoints that more than one package needs (free of ROS)."""

from __future__ import annotations


def request_service(robot_name: str) -> str:
    """The field-request service of the agent commanding ``robot_name``.

    One service per agent, so that the requester's identity is the endpoint it calls (which
    SROS2 permissions can restrict to that robot's enclave), never a field of the message.
    Relative: a team's namespace applies."""
    return f"et/request_fields/{robot_name}"


def agent_node_name(robot_name: str) -> str:
    """The agent node that commands ``robot_name`` (unique per robot); its e-stop reset is
    ``/<this>/reset_estop``."""
    return f"et_agent_{robot_name}"
