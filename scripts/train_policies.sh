#!/usr/bin/env bash
# The exact training command behind a shipped policy (policies/<name>/): its recipe in
# ros_ws/src/et_core/et_core/recipes.py. Extra flags override the recipe's.
# Usage: bash scripts/train_policies.sh <name> [seed] [flags]   e.g.  bash scripts/train_policies.sh pushing-event 0
# Each run writes runs/<name>-s<seed>/ (log.csv, checkpoint.pt, policy/); --resume continues one.
# Every recipe x three seeds, evaluated and shipped (a -source recipe is trained, never shipped):
# python scripts/reproduce.py
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=/dev/null
source scripts/env.sh
name=$1
seed=${2:-0}
shift $(( $# >= 2 ? 2 : 1 ))
exec python -m et_core.train --recipe "$name" --seed "$seed" --out "runs/$name-s$seed" \
    --no-progress "$@"
