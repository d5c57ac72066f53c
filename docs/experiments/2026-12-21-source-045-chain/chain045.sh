#!/bin/bash
# 2026-12-21 experiment (issue 9): seed 0's -dr chain with the source stopped at validation 0.45
# (74.8k updates in the 2026-12-20 run) instead of 0.75 (92.8k): does the event phase still get there?
cd /work/main && source scripts/env.sh
export PYTHONPATH=/work/wt20/ros_ws/src/et_core:$PYTHONPATH
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
start=$(date +%s)
python -m et_core.train --recipe pushing-high-dr-source --seed 0 --stop-at-success 0.45 --out runs/s20/src045-s0 --no-progress > runs/s20/src045.out 2>&1
mid=$(date +%s)
python -m et_core.train --recipe pushing-event-dr --seed 0 --init-from runs/s20/src045-s0/checkpoint.pt --out runs/s20/event-from045-s0 --no-progress > runs/s20/event-from045.out 2>&1
end=$(date +%s)
echo "source_s $((mid-start)) event_s $((end-mid)) total_s $((end-start))" > runs/s20/chain045.done
