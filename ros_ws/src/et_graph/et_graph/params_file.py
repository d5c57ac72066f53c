"""The launch file's params file (``config/sim_graph.params.yaml``), written from the nodes'
contracts (``et_core.contract``): every default there is the contract's.

    python -m et_graph.params_file            # rewrite the committed file
    python -m et_graph.params_file --check    # exit 1 if it differs from the contracts
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml
from et_core.contract import Spec, specs

from et_graph.bringup import CONTRACTS

PATH = Path(__file__).resolve().parents[1] / "config" / "sim_graph.params.yaml"
"""The committed file (in the source tree; colcon installs it under share/et_graph/config)."""

SECTIONS: dict[str, tuple[tuple[str, str], tuple[str, ...], dict]] = {
    "et_sim": (("et_sim", "sim_node"), ("task", "mode"), {}),
    "et_server": (
        ("et_server", "server_node"),
        ("task", "state_file", "snapshot_timeout_s"),
        {"use_sim_time": True},
    ),
    "et_recorder": (("et_server", "recorder_node"), ("output",), {}),
}
"""Node name -> (its executable, the parameters left out, ROS parameters added). Left out: what
the launch arguments set per run (task, mode, record's output) or the plan computes per run
(a server's state file, its freeze timeout from the mode), which a params file applied on top
of the plan would otherwise undo. Derived defaults (robot names) are left out too. Agents are
keyed by robot (``et_agent_robot_<k>``): none here."""

HEADER = """\
# Parameters of the simulated graph (ros2 launch et_graph sim_graph.launch.py), applied on top of
# what the launch file computes (et_graph.bringup.node_specs). Written from the nodes' contracts
# (et_sim/contract.py, et_server/contract.py) by `python -m et_graph.params_file`: do not edit;
# edit a copy and pass it as params_file:=<path>. Per-run values (task, policy, mode, record)
# are launch arguments. A robot's agent is keyed by its node name, e.g.
#   et_agent_robot_0:
#     ros__parameters:
#       request_budget_s: 0.1
# (et_agent/contract.py lists an agent's parameters.)
"""


def _num(x: float) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _comment(s: Spec) -> str:
    bounds = (
        f"; in [{_num(s.low)}, {_num(s.high)}]" if s.low is not None and s.high is not None else ""
    )
    return f"    # {s.text()}{bounds}"


def _value(value) -> str:
    # JSON is YAML: quoted strings, lowercase booleans, [a, b] lists.
    text = json.dumps(list(value) if isinstance(value, tuple) else value)
    assert yaml.safe_load(text) == (list(value) if isinstance(value, tuple) else value), text
    return text


def render() -> str:
    """The file's text, from the contracts."""
    lines = [HEADER.rstrip("\n")]
    for node, (executable, left_out, added) in SECTIONS.items():
        lines += [f"{node}:", "  ros__parameters:"]
        for s in specs(CONTRACTS[executable]):
            if s.name in left_out or s.derived:
                continue
            lines += [_comment(s), f"    {s.name}: {_value(s.default)}"]
        for name, value in added.items():
            lines += [f"    {name}: {_value(value)}"]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 if stale")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        if PATH.read_text() != text:
            print(
                f"{PATH} differs from the contracts: python -m et_graph.params_file",
                file=sys.stderr,
            )
            return 1
        return 0
    PATH.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
