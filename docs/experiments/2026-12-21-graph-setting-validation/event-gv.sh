#!/bin/bash
# 2026-12-21 (issue 9): a seed's event phase from the 0.45 source (runs/s20, commit a438b79), validated in pushing-dr AND the
# graph's setting (--validate-graph-setting); usage: bash event-gv.sh SEED MAX_WALL_S
cd /work/main && source scripts/env.sh
export PYTHONPATH=/work/main/ros_ws/src/et_core:$PYTHONPATH
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
start=$(date +%s)
python -m et_core.train --recipe pushing-event-dr --seed $1 --init-from runs/s20/src045-s$1/checkpoint.pt \
  --validate-graph-setting --max-wall-s $2 \
  --out runs/s22/event-gv-s$1 --no-progress > runs/s22/event-gv-s$1.out 2>&1
echo "rc $? elapsed_s $(( $(date +%s) - start ))" > runs/s22/event-gv-s$1.done
