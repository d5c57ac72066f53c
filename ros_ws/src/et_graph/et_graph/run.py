"""Launch-free orchestrator: runs the ROS 2 graph (sim, server, agents, recorder) for K episodes.

    python scripts/run_graph.py --policy policies/pushing-event --episodes 3

Starts every node as its own process (the executables colcon installed under
``ros_ws/install/<pkg>/lib/<pkg>/``, which is what ``ros2 run`` runs) with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and its own ``ROS_DOMAIN_ID``, waits until the
graph is connected, runs the episodes (seeds ``--seed-base + k``, by default the offline
evaluation's seeds), prints per-episode success, E and C and a summary, stops everything
(SIGINT, then SIGTERM, then SIGKILL), reads the MCAP back and plots the run to a PNG. Exits
non-zero if a node failed. The command line's code (``main``); the library is ``et_graph.graph``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from dataclasses import asdict
from pathlib import Path

from et_core.cli import options_from_args

from et_graph.graph import EpisodeReport, Graph, GraphOptions, plot_run, read_recording

RUN_FILES = ("run.mcap", "episodes.json", "run.png", "logs")
"""What a run writes into its ``--out`` folder: all of one run, never two."""


def make_parser(root: Path) -> argparse.ArgumentParser:
    """The command line: the run's own flags, then one per ``GraphOptions`` field (its
    docstring and default); ``--policy`` and ``--out`` default under the repository ``root``."""
    from et_core.cli import add_dataclass_flags
    from et_core.evaluate import EVAL_SEED_BASE

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=str(root / "policies" / "pushing-event"))
    parser.add_argument(
        "--comm-mode",
        default=None,
        help="check the policy was trained with this mode (event/high/low/none)",
    )
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed-base", type=int, default=EVAL_SEED_BASE)
    parser.add_argument(
        "--out",
        default=str(root / "runs" / "graph"),
        help="the run's folder (recording, episodes.json, run.png, logs/); one that holds a run "
        "already is refused unless --overwrite",
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the run already in --out (its recording, report, plot and logs)",
    )
    parser.add_argument("--no-record", action="store_true")
    parser.add_argument(
        "--goal",
        type=float,
        nargs=2,
        default=None,
        metavar=("X", "Y"),
        help="goal [m] instead of the task's (the policy was trained for that)",
    )
    add_dataclass_flags(
        parser.add_argument_group("graph options"),
        GraphOptions,
        defaults_from_dataclass=True,
        exclude=("policy", "record", "log_dir", "extra_sim_params"),
    )
    return parser


def main(argv: list[str] | None = None, *, root: Path | None = None) -> int:
    """The orchestrator's command line: K episodes through the graph, a report, the recording
    read back and plotted. ``root`` is the repository (default: the current directory):
    ``--policy`` and ``--out`` default under it. 0: every node exited cleanly; 1: a node failed
    or the run stopped; 2: a bad policy or task file (one line on stderr, no node started)."""
    args = make_parser(Path.cwd() if root is None else root).parse_args(argv)

    from et_core.config import load_task_config
    from et_core.policy import PolicyError, load_policy

    # Check what the nodes will load here, so a bad file is one line, not a node's log entry.
    try:
        task_config = load_task_config(args.task)
        policy = load_policy(args.policy, task_config)
    except (PolicyError, ValueError, KeyError, OSError) as error:
        print(f"run_graph: {error}", file=sys.stderr)
        return 2
    if args.comm_mode and policy.comm_mode != args.comm_mode:
        print(
            f"run_graph: {args.policy} was trained with comm mode {policy.comm_mode}, "
            f"not {args.comm_mode}",
            file=sys.stderr,
        )
        return 2
    if args.episodes < 1:
        print(f"run_graph: --episodes must be >= 1, got {args.episodes}", file=sys.stderr)
        return 2
    out = Path(args.out)
    previous = [out / name for name in RUN_FILES if (out / name).exists()]
    if previous and not args.overwrite:
        print(
            f"run_graph: {out} already holds a run ({', '.join(p.name for p in previous)}); "
            "choose another --out or pass --overwrite",
            file=sys.stderr,
        )
        return 2
    for path in previous:  # --overwrite: nothing of the old run stays beside the new one
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    out.mkdir(parents=True, exist_ok=True)
    record = None if args.no_record else str(out / "run.mcap")
    options = options_from_args(
        GraphOptions,
        args,
        policy=args.policy,
        record=record,
        log_dir=str(out / "logs"),
        extra_sim_params=[],
    )
    graph = Graph(options)
    reports: list[EpisodeReport] = []
    failure = None
    try:
        graph.start()
        print(f"run_graph: domain {graph.domain_id}, loopback only; waiting for the graph ...")
        graph.wait_ready()
        if args.goal:
            graph.set_goal(*args.goal)
        for k in range(args.episodes):
            report = graph.run_episode(k, args.seed_base + k)
            reports.append(report)
            print(
                f"episode {k:3d} seed {report.seed}: success {int(report.success)}  "
                f"E {report.performance:8.2f}  C {report.comm_cost:5d}  "
                f"final distance {report.final_distance_m:.3f} m  ({report.wall_s:.1f} s)"
                + (f"  lost agents {report.lost_agents}" if report.lost_agents else ""),
                flush=True,
            )
    except (RuntimeError, TimeoutError) as error:
        failure = str(error)
        print(f"run_graph: {error}", file=sys.stderr)
    finally:
        codes = graph.stop()
    bad = {name: code for name, code in codes.items() if code not in (0, None)}
    if reports:
        n = len(reports)
        print(
            f"summary: {n} episodes, success {sum(r.success for r in reports) / n:.2f}, "
            f"mean E {sum(r.performance for r in reports) / n:.2f}, "
            f"mean C {sum(r.comm_cost for r in reports) / n:.1f}"
        )
        (out / "episodes.json").write_text(json.dumps([asdict(r) for r in reports], indent=2))
    if record and Path(record).exists():
        recording = read_recording(record)
        print("recorded:", ", ".join(f"{t} {c}" for t, c in sorted(recording["counts"].items())))
        plot_run(
            recording,
            args.goal or getattr(graph.config.episode, "goal_m", None),  # None: per episode
            out / "run.png",
            reports,
            graph.config.success_radius_m,
        )
        print(f"wrote {record} and {out / 'run.png'}")
    if bad:
        print(
            f"run_graph: nodes exited with errors: {bad}; logs in {options.log_dir}",
            file=sys.stderr,
        )
    return 1 if (bad or failure) else 0
