"""Regenerate docs/results.md and its figures (docs/img/) from the shipped policies.

    source scripts/env.sh
    python scripts/make_results.py                  # 1000 evaluation episodes per policy
    python scripts/make_results.py --episodes 200   # quicker
    python scripts/make_results.py --help           # every option

The page is built by ``et_core.results`` (the pure-Python core); this script only runs it with
this repository as the root, so the default paths are ``policies/``, ``runs/`` and
``docs/results.md`` here, wherever it is started from.
"""

from __future__ import annotations

from pathlib import Path

from et_core.results import main

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    raise SystemExit(main(root=ROOT))
