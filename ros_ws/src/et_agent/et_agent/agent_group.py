"""Several agent nodes in one process (one executor), for large teams.

    agent_group --task pushing --policy policies/pushing-event \\
        --agent /team_0:0:robot_0 --agent /team_0:1:robot_1 ...

Each ``--agent NAMESPACE:INDEX:ROBOT`` becomes an :class:`AgentNode` with those parameters;
with many robots this keeps the process count (and DDS discovery) modest.
"""

from __future__ import annotations

import argparse
import sys

from et_core.names import agent_node_name
from et_ros.main import run_nodes
from rclpy.parameter import Parameter

from et_agent.agent_node import AgentNode, stop_robot


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="pushing")
    parser.add_argument("--policy", required=True)
    parser.add_argument(
        "--request-budget-s",
        type=float,
        default=0.05,
        help="how long each agent waits for its field answer before acting [s]",
    )
    parser.add_argument(
        "--stale-after-s",
        type=float,
        default=0.5,
        help="stop the robot when no broadcast came for this long [s]",
    )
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
    options = parse(own)

    def make_nodes():
        for spec in options.agent:
            namespace, index, robot = spec.split(":")
            yield AgentNode(
                name=agent_node_name(robot),
                namespace=namespace or None,
                overrides=[
                    Parameter("task", value=options.task),
                    Parameter("policy", value=options.policy),
                    Parameter("agent_index", value=int(index)),
                    Parameter("robot_name", value=robot),
                    Parameter("request_budget_s", value=options.request_budget_s),
                    Parameter("stale_after_s", value=options.stale_after_s),
                ],
            )

    run_nodes("agent_group", make_nodes, argv, on_exit=stop_robot)


if __name__ == "__main__":
    main()
