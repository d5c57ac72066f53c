#!/bin/bash
# 2026-12-21 (issue 9): seed 1's event phase with the committed recipe (validation in the graph's setting
# too; the wall cap raised, as this host runs slower today), from the seed-1 0.45 source (runs/s20): does it stop where
# the run shipped in commit c69ff50 did, with the shipped weights? usage: bash event-recipe-s1.sh
cd "$(git rev-parse --show-toplevel)" && source scripts/env.sh
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
start=$(date +%s)
python -m et_core.train --recipe pushing-event-dr --seed 1 --init-from runs/s20/src045-s1/checkpoint.pt --max-wall-s 3600 \
  --out runs/s22/event-recipe-s1 --no-progress > runs/s22/event-recipe-s1.out 2>&1
echo "rc $? elapsed_s $(( $(date +%s) - start ))" > runs/s22/event-recipe-s1.done
