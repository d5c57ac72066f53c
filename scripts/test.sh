#!/usr/bin/env bash
# Bootstrap the workspace, then lint and test. Extra arguments are passed to pytest, e.g.
#   bash scripts/test.sh -k workspace -x
# Exits non-zero if bootstrap, either ruff check or pytest fails (lint and tests all run,
# so one invocation reports every failure).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

bash scripts/bootstrap.sh
# The robot profile (Python 3.12, no torch) for tests/graph/test_robot_profile.py.
robot_rc=0
bash scripts/bootstrap_robot.sh || robot_rc=$?
if ((robot_rc == 3)); then
    echo "[test] WARNING: no Python 3.12 here: the robot-profile test is skipped" >&2
elif ((robot_rc)); then
    echo "[test] robot profile bootstrap failed" >&2
    exit "$robot_rc"
fi
# shellcheck source=scripts/env.sh
source scripts/env.sh

rc=0
echo "[test] ruff check ." >&2
ruff check . || rc=1
echo "[test] ruff format --check ." >&2
ruff format --check . || rc=1
echo "[test] pytest" >&2
python -m pytest -q tests "$@" || rc=1

if ((rc)); then
    echo "[test] FAILED" >&2
else
    echo "[test] OK" >&2
fi
exit "$rc"
