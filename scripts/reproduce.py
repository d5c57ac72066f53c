"""Reproduce the shipped policies: every recipe x seed trained by Ray Tune, the best seed on
validation shipped, the results page regenerated.

    source scripts/env.sh
    python scripts/reproduce.py                                   # 6 policies x seeds 0 1 2
    python scripts/reproduce.py --policies pushing-event --seeds 0 1 2
    python scripts/reproduce.py --search '{"actor_lr": [1e-4, 3e-4]}' --no-ship   # a grid
    python scripts/reproduce.py --address HOST:6379               # an existing Ray cluster

The command line of ``et_core.reproduce`` (the Ray Tune driver, locally in a loopback-only
network namespace), with this repository as the root: ``runs/``, ``policies/``, and
``scripts/ship_policy.py`` and ``scripts/make_results.py`` for shipping and the results page.
"""

from __future__ import annotations

import sys
from pathlib import Path

from et_core.reproduce import main

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    raise SystemExit(main(root=ROOT, command=[sys.executable, __file__]))
