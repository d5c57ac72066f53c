"""The simulated graph for an apt or Docker install of ROS 2 Jazzy, where ``ros2 launch`` exists.

    ros2 launch et_graph sim_graph.launch.py policy:=/path/to/policies/pushing-event
    ros2 launch et_graph sim_graph.launch.py policy:=... mode:=lockstep record:=/tmp/run.mcap \\
        params_file:=/path/to/my.params.yaml

Starts the same nodes with the same parameters as the launch-free orchestrator
(``scripts/run_graph.py``): both take them from :func:`et_graph.bringup.node_specs`. The
``params_file`` (default: this package's ``config/sim_graph.params.yaml``, those defaults
written out) is applied on top, so a user edits parameters the ROS way. Episodes start when
something calls ``/et/sim/reset`` and ``/et/server/reset`` (``et_interfaces/srv/ResetEpisode``),
as the orchestrator does; the launch file only brings the graph up.
"""

from __future__ import annotations

from pathlib import Path

from et_core.config import load_task_config
from et_graph.bringup import node_specs
from et_graph.graph import GraphOptions
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

DEFAULT_PARAMS = Path(__file__).resolve().parent.parent / "config" / "sim_graph.params.yaml"


def _nodes(context) -> list[Node]:
    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    options = GraphOptions(
        task=arg("task"), policy=arg("policy"), mode=arg("mode"), record=arg("record") or None
    )
    params_file = arg("params_file")
    config = load_task_config(options.task)
    specs = node_specs(options, config.num_agents, config.timing.control_period_s)
    return [
        Node(
            package=spec.package,
            executable=spec.executable,
            name=spec.node_name,
            namespace=spec.namespace or None,
            parameters=[spec.parameters, *([params_file] if params_file else [])],
            output="screen",
        )
        for spec in specs
    ]


def generate_launch_description() -> LaunchDescription:
    defaults = GraphOptions()
    return LaunchDescription(
        [
            DeclareLaunchArgument("policy", description="policy directory (policies/<name>)"),
            DeclareLaunchArgument("task", default_value=defaults.task),
            DeclareLaunchArgument(
                "mode", default_value="realtime", description="realtime or lockstep"
            ),
            DeclareLaunchArgument("record", default_value="", description="MCAP file ('': off)"),
            DeclareLaunchArgument("params_file", default_value=str(DEFAULT_PARAMS)),
            OpaqueFunction(function=_nodes),
        ]
    )
