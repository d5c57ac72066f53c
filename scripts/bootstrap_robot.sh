#!/usr/bin/env bash
# The robot profile: a Python 3.12 venv (.venv-robot) and workspace (ros_ws/install-robot) with
# what a robot runs -- the agent nodes (policy runtime + safety layer) and the recorder -- and
# no torch, pymunk or matplotlib (requirements/robot.txt). Jazzy robots run Ubuntu 24.04, whose
# Python is 3.12; the development profile (scripts/bootstrap.sh) is 3.11.
#
#   bash scripts/bootstrap_robot.sh && source scripts/robot_env.sh
#
# Idempotent like bootstrap.sh (pip and colcon run only when their inputs changed).
#   PYTHON312=/path/to/python3.12   the interpreter (default: python3.12 on PATH, else pyenv's)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
log() { printf '[bootstrap-robot] %s\n' "$*" >&2; }
die() { printf '[bootstrap-robot] ERROR: %s\n' "$*" >&2; exit 1; }

VENV="$ROOT/.venv-robot"
VPY="$VENV/bin/python"
PIP_STAMP="$VENV/.et-bootstrap-pip-stamp"
BUILD_STAMP="$ROOT/ros_ws/install-robot/.et-bootstrap-build-stamp"
PACKAGES=(et_interfaces et_core et_ros et_agent et_server)

if [[ ! -x "$VPY" ]]; then
    PYTHON312="${PYTHON312:-}"
    if [[ -z "$PYTHON312" ]]; then
        for candidate in "$(command -v python3.12 || true)" "$HOME"/.pyenv/versions/3.12*/bin/python3.12; do
            if [[ -x "$candidate" ]] && "$candidate" -c 'import sys' 2>/dev/null; then
                PYTHON312="$candidate"
                break
            fi
        done
    fi
    if [[ -z "$PYTHON312" ]]; then
        log "no Python 3.12 found (set PYTHON312=/path/to/python3.12)"
        exit 3  # scripts/test.sh: the robot-profile test is then skipped, with this reason
    fi
    log "creating $VENV with $PYTHON312"
    "$PYTHON312" -m venv "$VENV"
fi
"$VPY" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' \
    || die "$VENV is not Python 3.12; delete it and re-run"
export VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH"
unset PYTHONHOME PYTHONPATH

req_hash="$(cat requirements/robot.txt requirements/robot-ros.txt requirements/lock-robot.txt \
    scripts/bootstrap_robot.sh \
    | sha256sum | cut -d' ' -f1)"
if [[ ! -f "$PIP_STAMP" || "$(cat "$PIP_STAMP")" != "$req_hash" ]]; then
    log "installing requirements/robot.txt and robot-ros.txt"
    PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1 "$VPY" -m pip install -q \
        -r requirements/robot.txt -r requirements/robot-ros.txt -c requirements/lock-robot.txt 2>&1 | { grep -v -E "^WARNING: Location 'file://.*' is ignored" || true; }
    echo "$req_hash" > "$PIP_STAMP"
fi
# The wheels' CMake files name their build host's include paths (see bootstrap.sh).
WHEEL_PY_INC=/opt/python/cp312-cp312/include/python3.12
WHEEL_NP_INC=/opt/python/cp312-cp312/lib/python3.12/site-packages/numpy/_core/include
PY_INC="$("$VPY" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
NP_INC="$("$VPY" -c 'import numpy; print(numpy.get_include())')"
[[ -f "$PY_INC/Python.h" ]] || die "Python 3.12 headers missing at $PY_INC"
mapfile -d '' cmake_files < <(grep -rlZ --include='*.cmake' -F \
    -e "$WHEEL_PY_INC" -e "$WHEEL_NP_INC" "$VENV/share" 2>/dev/null || true)
if ((${#cmake_files[@]})); then
    sed -i -e "s|$WHEEL_PY_INC|$PY_INC|g" -e "s|$WHEEL_NP_INC|$NP_INC|g" "${cmake_files[@]}"
fi
export AMENT_PREFIX_PATH="$VENV"
unset COLCON_PREFIX_PATH CMAKE_PREFIX_PATH

src_hash="$( { echo "$req_hash"; cd ros_ws/src; find "${PACKAGES[@]}" -type f \
    -not -path '*/__pycache__/*' -not -path '*.egg-info/*' -print0 | LC_ALL=C sort -z \
    | xargs -0 sha256sum; } | sha256sum | cut -d' ' -f1)"
if [[ ! -f "$BUILD_STAMP" || "$(cat "$BUILD_STAMP")" != "$src_hash" ]]; then
    log "colcon build ${PACKAGES[*]} for Python 3.12 (ros_ws/install-robot)"
    mkdir -p ros_ws/log-robot
    colcon_log="$ROOT/ros_ws/log-robot/bootstrap-colcon.log"
    if (cd ros_ws && colcon --log-base log-robot build --base-paths src \
            --packages-select "${PACKAGES[@]}" --build-base build-robot \
            --install-base install-robot --symlink-install \
            --cmake-args -DBUILD_TESTING=OFF) >"$colcon_log" 2>&1; then
        grep -E '^(Finished|Failed|Aborted)' "$colcon_log" >&2 || true
    else
        tail -n 40 "$colcon_log" >&2
        die "colcon build failed (full output: $colcon_log)"
    fi
    echo "$src_hash" > "$BUILD_STAMP"
fi
log "done: source scripts/robot_env.sh"
