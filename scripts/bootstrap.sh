#!/usr/bin/env bash
# Set up (or refresh) the development workspace: venv, Python/ROS wheels, colcon build.
#
# Idempotent and quick when nothing changed:
#   - pip runs only when requirements/*.txt (or this script) changed since the last successful
#     install (hash stored in .venv/.et-bootstrap-pip-stamp; deleting .venv resets it);
#   - colcon runs only when ros_ws/src or the pip stamp changed since the last successful build
#     (hash stored in ros_ws/install/.et-bootstrap-build-stamp).
#
# Environment knobs:
#   PYTHON=python3.11      interpreter used to create .venv (must be CPython 3.11: the ROS
#                          wheels are cp311 only)
#   ET_FORCE_PIP=1         reinstall requirements even if the stamp matches
#   ET_FORCE_BUILD=1       run colcon build even if the sources did not change
#   ET_ALLOW_CUDA_TORCH=1  allow pip to pick a non-CPU torch wheel (multi-GB download)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

PYTHON="${PYTHON:-python3.11}"
VENV="$ROOT/.venv"
VPY="$VENV/bin/python"
PIP_STAMP="$VENV/.et-bootstrap-pip-stamp"
BUILD_STAMP="$ROOT/ros_ws/install/.et-bootstrap-build-stamp"

log() { printf '[bootstrap] %s\n' "$*" >&2; }
die() { printf '[bootstrap] ERROR: %s\n' "$*" >&2; exit 1; }

# --- 0. machine prerequisites -------------------------------------------------------------
# cmake, make and a C/C++ compiler are needed to build et_interfaces (rosidl generators).
for tool in cmake make cc c++; do
    command -v "$tool" >/dev/null 2>&1 \
        || die "'$tool' not found (Debian: apt-get install cmake build-essential)"
done

# --- 1. virtual environment ---------------------------------------------------------------
if [[ ! -x "$VPY" ]]; then
    command -v "$PYTHON" >/dev/null 2>&1 || die "'$PYTHON' not found (need CPython 3.11)"
    log "creating $VENV with $PYTHON"
    "$PYTHON" -m venv "$VENV"
fi
"$VPY" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
    || die "$VENV is not Python 3.11 (the ROS wheels are cp311); delete it and re-run"

# Use the venv for everything below (colcon, CMake's FindPython3, setup.py invocations).
export VIRTUAL_ENV="$VENV"
export PATH="$VENV/bin:$PATH"
unset PYTHONHOME

# --- 2. Python packages -------------------------------------------------------------------
REQ_FILES=(requirements/base.txt requirements/ros.txt requirements/dev.txt requirements/train.txt
           requirements/lock-dev.txt)
req_hash="$(cat "${REQ_FILES[@]}" "$ROOT/scripts/bootstrap.sh" | sha256sum | cut -d' ' -f1)"

if [[ "${ET_FORCE_PIP:-0}" == 1 || ! -f "$PIP_STAMP" || "$(cat "$PIP_STAMP")" != "$req_hash" ]]
then
    export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1 PIP_PROGRESS_BAR=off

    # Guard: requirements/base.txt pins torch==2.13.0, which on these machines resolves to the
    # CPU wheel lying on disk (2.13.0+cpu via pip's find-links). Where that wheel is missing,
    # PyPI would serve the multi-GB CUDA build instead: check before downloading anything.
    torch_have="$("$VPY" -c 'import importlib.metadata as m
try: print(m.version("torch"))
except m.PackageNotFoundError: print("")')"
    if [[ "$torch_have" != 2.13.0+cpu && "${ET_ALLOW_CUDA_TORCH:-0}" != 1 ]]; then
        report="$(mktemp)"
        "$VPY" -m pip install --quiet --dry-run --no-deps --ignore-installed \
            --report "$report" "torch==2.13.0"
        torch_pick="$("$VPY" -c 'import json, sys
print(json.load(open(sys.argv[1]))["install"][0]["metadata"]["version"])' "$report")"
        rm -f "$report"
        [[ "$torch_pick" == *+cpu ]] || die "pip would install torch $torch_pick (not a CPU \
build, multi-GB). Provide the CPU wheel, e.g. PIP_EXTRA_INDEX_URL=\
https://download.pytorch.org/whl/cpu, or set ET_ALLOW_CUDA_TORCH=1."
    fi

    log "installing ${REQ_FILES[*]}"
    # One resolver run over all the files, so the exact torch pin constrains every package
    # that depends on torch (e.g. vmas) and the on-disk CPU wheel is used.
    # (-q; the grep drops pip's harmless per-package notes about the machine's local file://
    # indexes that do not carry a package.)
    # The lock (scripts/lock.sh) pins every transitive dependency too, as constraints.
    "$VPY" -m pip install -q \
        -r requirements/base.txt -r requirements/ros.txt -r requirements/dev.txt \
        -r requirements/train.txt -c requirements/lock-dev.txt 2>&1 \
        | { grep -v -E "^WARNING: Location 'file://.*' is ignored" || true; }
    echo "$req_hash" > "$PIP_STAMP"
else
    log "requirements unchanged, skipping pip"
fi

# --- 3. CMake include-path fix for the ROS wheels -----------------------------------------
# The ROS wheels' exported CMake config files (~20 *.cmake under $VIRTUAL_ENV/share) hard-code
# include directories of the machine the wheels were built on (a manylinux image):
#   /opt/python/cp311-cp311/include/python3.11
#   /opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include
# Those do not exist here, so building any package with rosidl_generate_interfaces stops with
# "Imported target ... includes non-existent path". Rewrite them to this venv's Python headers
# and numpy headers. Idempotent: once rewritten, the old prefixes no longer match.
WHEEL_PY_INC=/opt/python/cp311-cp311/include/python3.11
WHEEL_NP_INC=/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include
PY_INC="$("$VPY" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
NP_INC="$("$VPY" -c 'import numpy; print(numpy.get_include())')"
[[ -f "$PY_INC/Python.h" ]] \
    || die "Python headers missing at $PY_INC (Debian: apt-get install python3.11-dev)"
mapfile -d '' cmake_files < <(grep -rlZ --include='*.cmake' -F \
    -e "$WHEEL_PY_INC" -e "$WHEEL_NP_INC" "$VENV/share" 2>/dev/null || true)
if ((${#cmake_files[@]})); then
    log "rewriting wheel include paths in ${#cmake_files[@]} CMake files"
    sed -i -e "s|$WHEEL_PY_INC|$PY_INC|g" -e "s|$WHEEL_NP_INC|$NP_INC|g" "${cmake_files[@]}"
fi

# --- 4. colcon build ----------------------------------------------------------------------
# Nothing sets AMENT_PREFIX_PATH for a venv; without it ament_index cannot find the wheel
# packages' share/ folders (colcon also turns it into CMAKE_PREFIX_PATH).
export AMENT_PREFIX_PATH="$VENV"
unset COLCON_PREFIX_PATH CMAKE_PREFIX_PATH

# What needs a rebuild: with --symlink-install colcon links each Python package directory
# (src/<pkg>/<pkg> -> build/<pkg>/<pkg>), so edits to *.py files inside it are live without one.
# Hash the contents of every other file (package.xml, setup.py, setup.cfg, CMakeLists.txt,
# msg/srv, resource markers, configs), plus the list of all file names (new files/packages).
src_hash="$( {
    echo "$req_hash"
    cd ros_ws/src
    find . -type f -not -path '*/__pycache__/*' -not -path '*.egg-info/*' -not -name '*.pyc' \
        | LC_ALL=C sort
    find . -type f \( -not -name '*.py' -o -name setup.py \) -not -path '*/__pycache__/*' \
        -not -path '*.egg-info/*' -not -name '*.pyc' -print0 \
        | LC_ALL=C sort -z | xargs -0 -r sha256sum
} | sha256sum | cut -d' ' -f1)"

if [[ "${ET_FORCE_BUILD:-0}" == 1 || ! -f ros_ws/install/setup.bash || ! -f "$BUILD_STAMP" \
      || "$(cat "$BUILD_STAMP")" != "$src_hash" ]]; then
    log "colcon build (ros_ws); output in ros_ws/log/bootstrap-colcon.log"
    rm -f "$BUILD_STAMP"
    mkdir -p ros_ws/log
    colcon_log="$ROOT/ros_ws/log/bootstrap-colcon.log"
    # Only the sequential executor is installed, so packages build one at a time. Without the
    # colcon-output extension there are no per-package logs: keep colcon's (long) direct output
    # in one file, show the per-package result lines, and the tail of the file on failure.
    if (cd ros_ws && colcon build --base-paths src --symlink-install \
            --cmake-args -DBUILD_TESTING=OFF) >"$colcon_log" 2>&1; then
        grep -E '^(Finished|Failed|Aborted)' "$colcon_log" >&2 || true
    else
        tail -n 60 "$colcon_log" >&2
        die "colcon build failed (full output: $colcon_log)"
    fi
    echo "$src_hash" > "$BUILD_STAMP"
else
    log "ros_ws/src unchanged, skipping colcon build"
fi
log "done"
