#!/usr/bin/env bash
# The main job: the ROS 2 graph in simulation with the shipped event-triggered pushing policy.
# Bootstraps what is missing, then runs the launch-free orchestrator (lockstep, loopback only).
# Extra arguments go to scripts/run_graph.py, e.g.  bash scripts/demo.sh --episodes 10
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/bootstrap.sh
# shellcheck source=scripts/env.sh
source scripts/env.sh
python scripts/run_graph.py --policy policies/pushing-event --episodes 3 --out runs/demo --overwrite "$@"
