"""Reproduce the shipped policies: the command line of ``et_core.reproduce`` (Ray Tune, every
recipe x seed, the best seed shipped, the results page regenerated; its docstring has the
examples), with this repository as the root: ``runs/``, ``policies/`` and ``scripts/``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from et_core.reproduce import main

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    raise SystemExit(main(root=ROOT, command=[sys.executable, __file__]))
