"""Several agent nodes in one process (one executor), for large teams.

    agent_group --task pushing --policy policies/pushing-event \\
        --agent /team_0:0:robot_0 --agent /team_0:1:robot_1 ...

Each ``--agent NAMESPACE:INDEX:ROBOT`` becomes an :class:`AgentNode` with those parameters;
with many robots this keeps the process count (and DDS discovery) modest. Every other flag is
an ``AgentParameters`` field (``--request-budget-s`` for ``request_budget_s``), given to every
agent; a flag left out keeps the contract's default.
"""

from __future__ import annotations

import argparse
import sys

from et_core.contract import add_flags
from et_core.names import agent_node_name
from et_ros.main import run_nodes
from rclpy.parameter import Parameter

from et_agent.agent_node import AgentNode, stop_robot
from et_agent.contract import AgentParameters

PER_AGENT = ("agent_index", "robot_name", "cmd_topic", "mocap_pose_topic", "latch_file")
"""Parameters that differ between the agents of a group: from ``--agent`` (or derived)."""


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_flags(parser, AgentParameters, exclude=PER_AGENT, required=("policy",))
    parser.add_argument(
        "--agent",
        action="append",
        required=True,
        help="NAMESPACE:INDEX:ROBOT, e.g. /team_1:2:robot_5 (namespace may be empty)",
    )
    return parser.parse_args(argv)


def main(args: list[str] | None = None) -> None:
    argv = sys.argv[1:] if args is None else args
    own = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    options = vars(parse(own))
    agents = options.pop("agent")

    def make_nodes():
        for spec in agents:
            namespace, index, robot = spec.split(":")
            yield AgentNode(
                name=agent_node_name(robot),
                namespace=namespace or None,
                overrides=[
                    *(Parameter(name, value=value) for name, value in options.items()),
                    Parameter("agent_index", value=int(index)),
                    Parameter("robot_name", value=robot),
                ],
            )

    run_nodes("agent_group", make_nodes, argv, on_exit=stop_robot)


if __name__ == "__main__":
    main()
