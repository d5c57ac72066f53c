#!/bin/bash
# 2026-12-21 (issue 9): the -dr chain (pushing-high-dr-source, then pushing-event-dr warm-started from it)
# with the pose noise's level drawn per episode (randomization.pose_noise_scale [0, 1]).
# Usage: bash chain.sh SEED   (runs from /work/wt21, the commit that adds the key)
seed=$1
cd /work/main && source scripts/env.sh
export PYTHONPATH=/work/wt21/ros_ws/src/et_core:$PYTHONPATH
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
start=$(date +%s)
python -m et_core.train --recipe pushing-high-dr-source --seed $seed --out runs/s21/src-s$seed --no-progress > runs/s21/src-s$seed.out 2>&1
mid=$(date +%s)
python -m et_core.train --recipe pushing-event-dr --seed $seed --init-from runs/s21/src-s$seed/checkpoint.pt --out runs/s21/event-s$seed --no-progress > runs/s21/event-s$seed.out 2>&1
end=$(date +%s)
echo "source_s $((mid-start)) event_s $((end-mid)) total_s $((end-start))" > runs/s21/chain-s$seed.done
