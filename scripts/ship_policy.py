"""Ship a trained policy: copy it under policies/<name>/ with its log and measured results.

    python scripts/ship_policy.py runs/pushing-event-s0 pushing-event [--episodes 1000]
    python scripts/ship_policy.py policies/pushing-event pushing-event   # re-evaluate in place

The command line of ``et_core.ship`` (best-validated weights, log, evaluation and regression
blocks in ``policy.json``, ``seeds.json`` for ``--seed-runs``), with this repository's
``policies/`` as the default ``--policies-dir``.
"""

from __future__ import annotations

from pathlib import Path

from et_core.ship import main

ROOT = Path(__file__).resolve().parent.parent

if __name__ == "__main__":
    raise SystemExit(main(root=ROOT))
