# Source after scripts/bootstrap_robot.sh: the Python 3.12 robot profile (no torch).
_ET_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export VIRTUAL_ENV="$_ET_ROOT/.venv-robot"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV"
unset PYTHONHOME PYTHONPATH COLCON_PREFIX_PATH CMAKE_PREFIX_PATH
_et_nounset=0; [[ $- == *u* ]] && _et_nounset=1 && set +u
# shellcheck disable=SC1091
source "$_ET_ROOT/ros_ws/install-robot/setup.bash"
((_et_nounset)) && set -u
# Loopback only, own domain, unless the caller set them (robot deployment widens them).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
unset _ET_ROOT _et_nounset
