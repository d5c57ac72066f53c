"""Names of the graph's endpoints that more than one package needs (free of ROS).

Topic and service names are relative (a team's namespace applies, ``/team_<t>``); the simulator
and the e-stop are not namespaced and use :func:`absolute` names."""

from __future__ import annotations


def request_service(robot_name: str) -> str:
    """The field-request service of the agent commanding ``robot_name``.

    One service per agent, so that the requester's identity is the endpoint it calls (which
    SROS2 permissions can restrict to that robot's enclave), never a field of the message.
    Relative: a team's namespace applies."""
    return f"et/request_fields/{robot_name}"


def peer_fields_service(robot_name: str) -> str:
    """Peer-to-peer scenario: the service on which the agent commanding ``robot_name`` serves
    that robot's own fields (``PeerFields``) to the other agents. Relative."""
    return f"et/peer_fields/{robot_name}"


def peer_cost_topic(robot_name: str) -> str:
    """Peer-to-peer scenario: the ledger (``CommCost``) of what the agent commanding
    ``robot_name`` returned this episode (its own answers and its self-requests). Relative."""
    return f"et/peer_cost/{robot_name}"


def agent_node_name(robot_name: str) -> str:
    """The agent node that commands ``robot_name`` (unique per robot); its e-stop reset is
    ``/<this>/reset_estop``."""
    return f"et_agent_{robot_name}"


TICK = "et/tick"
"""The simulator's step ticks (``StepTick``), per team."""
BROADCAST = "et/broadcast"
"""The server's payload broadcast of each step (``PayloadBroadcast``)."""
AGENT_STEPS = "et/agent_steps"
"""Every agent's decision of each step (``AgentStep``)."""
COMM_COST = "et/comm_cost"
"""The server's cost ledger after each charge (``CommCost``)."""
COMM_EVENTS = "et/comm_events"
"""Every field request, accepted or not (``CommEvent``)."""
EPISODE_RESULT = "et/episode_result"
"""The simulator's result of each episode (``EpisodeResult``), per team."""
SERVER_RESET = "et/server/reset"
"""A team's server: start an episode (``ResetEpisode``)."""
SERVER_SET_GOAL = "et/server/set_goal"
"""A team's server: move the goal (``SetGoal``)."""
SIM_RESET = "et/sim/reset"
"""The simulator (one for every team: use ``absolute``): start an episode."""
SIM_SET_GOAL = "et/sim/set_goal"
"""The simulator: move the goal."""
ESTOP = "et/estop"
"""The latched e-stop (``std_msgs/Bool``, True = stop; absolute)."""


def absolute(name: str) -> str:
    """A relative name in the root namespace."""
    return f"/{name}"


def in_namespace(namespace: str, name: str) -> str:
    """A relative name in ``namespace`` (``""`` or ``/team_<t>``), as an absolute name."""
    return f"{namespace}/{name}"
