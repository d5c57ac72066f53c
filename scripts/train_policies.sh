#!/usr/bin/env bash
# The exact training commands behind the shipped policies (policies/<name>/).
# Usage: bash scripts/train_policies.sh <name> [seed]   e.g.  bash scripts/train_policies.sh pushing-event 0
# Each run writes runs/<name>-s<seed>/ (log.csv, checkpoint.pt, policy/); --resume continues one.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=/dev/null
source scripts/env.sh
name=$1
seed=${2:-0}
shift $(( $# >= 2 ? 2 : 1 ))
task=${name%%-*}
mode=${name#*-}
common=(--task "$task" --comm-mode "$mode" --seed "$seed" --out "runs/$name-s$seed" --no-progress)
case $task in
  transport)
    # Table I batch 256; 16 parallel episodes, 2 updates per step; 10 minutes of 1 core.
    python -m et_core.train "${common[@]}" --num-envs 16 --updates-per-step 2 \
      --episodes 100000 --max-wall-s "${MAX_WALL_S:-600}" --learning-starts 5000 \
      --eval-every 800 --eval-episodes 200 --checkpoint-every 800 --threads 1 "$@" ;;
  pushing)
    # Batch 1024 instead of Table II's 4096: an update at 4096 costs ~108 ms on one core here,
    # four times the env step, so the smaller batch buys 3x more updates in the same time.
    python -m et_core.train "${common[@]}" --num-envs 16 --updates-per-step 1 \
      --batch-size 1024 --episodes 1000000 --max-wall-s "${MAX_WALL_S:-2700}" \
      --learning-starts 20000 --eval-every 320 --eval-episodes 200 --checkpoint-every 320 \
      --threads 1 "$@" ;;
  *) echo "unknown policy name $name (want transport-<mode> or pushing-<mode>)" >&2; exit 2 ;;
esac
