#!/usr/bin/env python3
"""Robot mode: run a trained policy on real robots under a motion-capture system (no simulator).

    python scripts/run_robots.py --rig docs/rig.example.yaml [--out runs/robot] [--software-estop]

The command line of ``et_graph.robots`` (pre-flight, the server, the agents with the safety
layer, the recorder; the rig file is ``et_graph.rig``). Exits 3 if pre-flight fails.
"""

from __future__ import annotations

from pathlib import Path

from et_graph.robots import main

ROOT = Path(__file__).resolve().parent.parent

if __name__ == "__main__":
    raise SystemExit(main(root=ROOT))
