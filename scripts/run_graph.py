#!/usr/bin/env python3
"""Launch-free orchestrator: runs the ROS 2 graph (sim, server, agents, recorder) for K episodes.

    python scripts/run_graph.py --policy policies/pushing-event --episodes 3

The command line of ``et_graph.run`` (the library: ``et_graph.graph``): per-episode success, E
and C, a summary, the MCAP read back and plotted. Exits 1 if a node failed, 2 for a bad policy
or task file.
"""

from __future__ import annotations

from pathlib import Path

from et_graph.run import main

ROOT = Path(__file__).resolve().parent.parent

if __name__ == "__main__":
    raise SystemExit(main(root=ROOT))
