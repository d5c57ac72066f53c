#!/usr/bin/env python3
"""Replay a recorded MCAP into the graph and compare the policy's decisions with the recorded ones.

    python scripts/replay.py runs/demo/run.mcap --policy policies/pushing-event --speed 4

The command line of ``et_graph.replay``: prints how many recorded decisions the replay
reproduced and how far the commands and snapshots differ. Exits 1 if none could be compared.
"""

from __future__ import annotations

from pathlib import Path

from et_graph.replay import main

ROOT = Path(__file__).resolve().parent.parent

if __name__ == "__main__":
    raise SystemExit(main(root=ROOT))
