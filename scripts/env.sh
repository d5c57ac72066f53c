# shellcheck shell=bash
# Source this file (do not execute it):  source scripts/env.sh
# Activates .venv and the colcon workspace overlay, and confines ROS traffic to loopback.
# Run scripts/bootstrap.sh first. Safe to source more than once, and from `set -euo pipefail`
# scripts (it relaxes -u only while sourcing files that need it, then restores it).

_et_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

if [[ ! -f "$_et_root/.venv/bin/activate" || ! -f "$_et_root/ros_ws/install/setup.bash" ]]; then
    echo "env.sh: workspace not bootstrapped; run: bash scripts/bootstrap.sh" >&2
    unset _et_root
    return 1
fi

# colcon's setup.bash reads unset variables (e.g. COLCON_TRACE), which fails under `set -u`.
case $- in *u*) _et_had_u=1 ;; *) _et_had_u=0 ;; esac
set +u

# shellcheck disable=SC1091
source "$_et_root/.venv/bin/activate"

# Nothing sets AMENT_PREFIX_PATH for a venv; without it ament_index cannot find the ROS wheels'
# share/ folders. Reset (not append) so re-sourcing does not accumulate entries;
# install/setup.bash below prepends the workspace packages.
export AMENT_PREFIX_PATH="$VIRTUAL_ENV"

# shellcheck disable=SC1091
source "$_et_root/ros_ws/install/setup.bash"

if ((_et_had_u)); then set -u; fi
unset _et_had_u _et_root

# Only Fast DDS is installed (ros-jazzy-rmw-fastrtps-cpp).
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"

# No ROS traffic may leave loopback on these (shared) machines: default Fast DDS discovery
# multicasts to 239.255.0.1:7400 on every interface. LOCALHOST keeps discovery and data on
# loopback (verified: 0 packets left loopback). This is forced for tests, CI and local demos;
# an explicit deployment mode must widen it itself, after sourcing this file.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
unset ROS_STATIC_PEERS
# A non-default domain id (default is 0), so our nodes do not meet other ROS users' nodes on
# this host. Override per run (e.g. one id per parallel test job) by setting it beforehand.
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
