#!/bin/bash
# 2026-12-21 (issue 9): continue a seed's event-gv run (stopped at the 0.95 target, the flag cleared in its
# checkpoint) with a stricter stop; usage: bash continue-gv.sh SEED STOP MAX_WALL_S
cd /work/main && source scripts/env.sh
export PYTHONPATH=/work/main/ros_ws/src/et_core:$PYTHONPATH
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
start=$(date +%s)
python -m et_core.train --recipe pushing-event-dr --seed $1 --init-from runs/s20/src045-s$1/checkpoint.pt \
  --validate-graph-setting --stop-at-success $2 --max-wall-s $3 --resume \
  --out runs/s22/event-gv-s$1 --no-progress > runs/s22/continue-gv-s$1.out 2>&1
echo "rc $? elapsed_s $(( $(date +%s) - start ))" > runs/s22/continue-gv-s$1.done
