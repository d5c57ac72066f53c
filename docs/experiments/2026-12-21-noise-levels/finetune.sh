#!/bin/bash
# 2026-12-21 experiment (issue 9): fine-tune a pushing-event-dr run of runs/s20 (trained at the full pose
# noise) on pushing-dr with the noise level drawn per episode; fixed budget, best return kept.
# Usage: bash finetune.sh SEED EPISODES
seed=$1; episodes=$2
cd /work/main && source scripts/env.sh
export PYTHONPATH=/work/wt21/ros_ws/src/et_core:$PYTHONPATH
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
python -m et_core.train --task pushing-dr --comm-mode event --num-envs 64 --updates-per-step 4 \
  --batch-size 256 --buffer-size 1000000 --learning-starts 51200 --eval-episodes 200 \
  --checkpoint-every 5120 --threads 1 --twin-critics --target-noise 0.2 --policy-delay 2 \
  --n-step 3 --actor-lr 1e-3 --critic-lr 1e-3 --comm-gate binary --ship-target-actor \
  --exact-request-cost --never-request-self --warm-start-acts --bf16-autocast --eval-every 640 \
  --select-by return --task-overrides '{"comm.penalty_lambda": 0.03}' \
  --init-from runs/s20/event-from045-s$seed/checkpoint.pt --seed $seed --episodes $episodes \
  --max-wall-s 1800 --out runs/s21/ft-s$seed --no-progress > runs/s21/ft-s$seed.out 2>&1
