#!/bin/bash
# 2026-12-21 (issue 9): seed 1's event phase (noise level drawn per episode) capped at 30 min side by side
# (104.8k updates); resumed alone with a 60-min cap to see where it reaches the recipe's stop.
cd /work/main && source scripts/env.sh
export PYTHONPATH=/work/wt21/ros_ws/src/et_core:$PYTHONPATH
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
python -m et_core.train --recipe pushing-event-dr --seed 1 --init-from runs/s21/src-s1/checkpoint.pt --out runs/s21/event-s1-cont --resume --max-wall-s 3600 --no-progress > runs/s21/event-s1-cont.out 2>&1
