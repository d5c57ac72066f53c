#!/usr/bin/env bash
# Entrypoint of the et-transport images (docker/Dockerfile): the container counterpart of
# scripts/env.sh. Sources apt ROS and the colcon overlay, activates the venv, confines ROS
# traffic to loopback unless told otherwise, then runs the command:
#   docker run --rm et-transport:sim ros2 run et_sim sim_node --ros-args -p task:=pushing
#
# Environment:
#   ET_DISCOVERY     unset or "localhost" (default): ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
#                    ROS_STATIC_PEERS cleared, whatever the caller set. "subnet": SUBNET range,
#                    caller's ROS_STATIC_PEERS kept. Anything else is an error.
#   ROS_DOMAIN_ID    default 42 (as scripts/env.sh).
#   RMW_IMPLEMENTATION  default rmw_fastrtps_cpp (as scripts/env.sh).
set -eo pipefail

ET_VENV="${ET_VENV:-/opt/et-venv}"
WS="${ET_WS:-/ws}"

# The ROS setup files read unset variables (e.g. COLCON_TRACE), so this script never sets -u.
# The "--" keeps this script's arguments (the command) away from the sourced files, as the
# ros:jazzy images' own /ros_entrypoint.sh does.
# shellcheck disable=SC1091
source /opt/ros/jazzy/setup.bash --
# shellcheck disable=SC1091
source "${WS}/ros_ws/install/setup.bash" --
# Last, so that the venv's python3 comes first on PATH (the orchestrator and the nodes need its
# torch, pymunk, mcap); ros2 itself keeps its /usr/bin/python3 shebang.
# shellcheck disable=SC1091
source "${ET_VENV}/bin/activate"

export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"

# Loopback only by default: Fast DDS's default discovery multicasts on every interface. Widening
# discovery is an explicit deployment choice (ET_DISCOVERY=subnet), never a side effect of how
# the container's network happens to be set up.
case "${ET_DISCOVERY:-localhost}" in
    localhost)
        export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
        unset ROS_STATIC_PEERS
        ;;
    subnet)
        export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
        echo "et-entrypoint: ET_DISCOVERY=subnet: ROS discovery reaches the container's" \
            "networks (domain ${ROS_DOMAIN_ID})" >&2
        ;;
    *)
        echo "et-entrypoint: ET_DISCOVERY must be 'localhost' or 'subnet', got" \
            "'${ET_DISCOVERY}'" >&2
        exit 2
        ;;
esac

exec "$@"
