#!/bin/bash
# 2026-12-21 (issue 9): a seed's event phase with the noise level drawn per episode, from the
# seed-SEED 0.45 source of runs/s20 (full noise); usage: bash event-levels.sh SEED
cd /work/main && source scripts/env.sh
export PYTHONPATH=/work/wt21/ros_ws/src/et_core:$PYTHONPATH
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
python -m et_core.train --recipe pushing-event-dr --seed $1 --init-from runs/s20/src045-s$1/checkpoint.pt \
  --task-overrides '{"comm.penalty_lambda": 0.03, "randomization.pose_noise_scale": [0.0, 1.0]}' \
  --out runs/s21/event-levels-s$1 --no-progress > runs/s21/event-levels-s$1.out 2>&1
