# ROS 2 Jazzy image of the workspace: apt ROS (Ubuntu 24.04, Python 3.12) + a venv for the
# non-ROS Python deps + colcon build. Mirrors scripts/bootstrap.sh step by step (the mapping is
# listed in docs/docker.md); the image uses apt ROS, so requirements/ros.txt (the ROS wheels of
# the pip-only path) is NOT installed here.
#
#   docker build -f docker/Dockerfile --target sim-graph -t et-transport:sim .
#   docker build -f docker/Dockerfile --target robot     -t et-transport:robot .
#
# Build arguments:
#   TORCH_INDEX_URL       empty (default): torch comes from pip's default index, where
#                         torch==2.13.0 for Linux is the multi-GB CUDA build. Pass a CPU-only
#                         index (PyTorch's CPU wheel index, see requirements/base.txt) to get
#                         2.13.0+cpu:  --build-arg TORCH_INDEX_URL=<cpu index url>
#   ET_ALLOW_CUDA_TORCH   0 (default): like bootstrap.sh, stop before downloading a non-CPU
#                         torch; 1 accepts it.
#
# Untested: the machines this was written on have no container engine (see docs/docker.md).

# --- 0. machine prerequisites (bootstrap.sh step 0) + ROS from apt -------------------------
FROM ros:jazzy-ros-base AS ros-deps
ARG DEBIAN_FRONTEND=noninteractive
# SHELL after the stage's ARG/ENV lines: hadolint 2.15 forgets a SHELL that an ARG or ENV follows
# (hadolint/hadolint#1252) and would lint the bash RUN lines as POSIX sh.
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
# Most of these are already in ros-base; listing them documents what the nodes need:
#   rclpy + message packages (geometry_msgs, std_msgs, builtin_interfaces, rosgraph_msgs),
#   the generators for et_interfaces (rosidl_default_generators, ament_cmake),
#   Fast DDS (Jazzy's default RMW; the only one the pip path installs), ros2cli + ros2run,
#   ros2launch + launch_ros (et_graph's launch/sim_graph.launch.py),
#   rosbag2 with the MCAP storage plugin (for `ros2 bag info` on our recordings),
#   colcon, compilers/cmake and the Python headers for the rosidl C extensions, pip and venv.
# Versions are not pinned (DL3008): the ROS apt repository only serves the latest release of
# each package; pin the base image by digest for a reproducible build.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
        ros-jazzy-rclpy \
        ros-jazzy-geometry-msgs \
        ros-jazzy-std-msgs \
        ros-jazzy-builtin-interfaces \
        ros-jazzy-rosgraph-msgs \
        ros-jazzy-rosidl-default-generators \
        ros-jazzy-rosidl-default-runtime \
        ros-jazzy-ament-cmake \
        ros-jazzy-rmw-fastrtps-cpp \
        ros-jazzy-ros2cli \
        ros-jazzy-ros2run \
        ros-jazzy-ros2launch \
        ros-jazzy-launch-ros \
        ros-jazzy-rosbag2 \
        ros-jazzy-rosbag2-storage-mcap \
        python3-colcon-common-extensions \
        python3-pip \
        python3-venv \
        python3-dev \
        build-essential \
        cmake \
    && rm -rf /var/lib/apt/lists/*
# Shared by both images: the entrypoint, and a non-root user (et, 10001:10001) who owns /data,
# the output (MCAP) volume.
COPY docker/entrypoint.sh /usr/local/bin/et-entrypoint
RUN chmod 0755 /usr/local/bin/et-entrypoint \
    && useradd --create-home --uid 10001 --user-group et \
    && install -d -o 10001 -g 10001 /data

# --- 1.+2. virtual environment and the non-ROS Python packages (bootstrap.sh steps 1, 2) ---
FROM ros-deps AS build
ARG TORCH_INDEX_URL=""
ARG ET_ALLOW_CUDA_TORCH=0
# The venv is "activated" for every later RUN (as bootstrap.sh exports VIRTUAL_ENV and PATH);
# ROS_LOG_DIR and MPLCONFIGDIR point at /tmp so that `docker run --user UID:GID` (e.g. for a
# bind-mounted /data) works as well.
ENV ET_VENV=/opt/et-venv \
    VIRTUAL_ENV=/opt/et-venv \
    PATH=/opt/et-venv/bin:$PATH \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_INPUT=1 \
    PIP_PROGRESS_BAR=off \
    ROS_LOG_DIR=/tmp/ros-log \
    MPLCONFIGDIR=/tmp/matplotlib
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
# --system-site-packages: apt's rclpy, message packages and colcon (under /usr/lib/python3 and
# /opt/ros) stay visible from the venv; pip installs our pins into the venv, shadowing any
# older apt copies (numpy, PyYAML, setuptools). /usr/bin/python3 is 3.12 (Ubuntu 24.04).
RUN /usr/bin/python3 -m venv --system-site-packages "$ET_VENV"
WORKDIR /ws
COPY requirements/base.txt requirements/lock-dev.txt requirements/
# Same torch guard as bootstrap.sh: unless a CPU torch is installed by now, resolve the pin with
# a dry run (metadata only) and stop before a multi-GB CUDA build is downloaded.
RUN grep -E '^torch==' requirements/base.txt > /tmp/torch.txt \
    && if [[ -n "$TORCH_INDEX_URL" ]]; then \
        python -m pip install --no-cache-dir --index-url "$TORCH_INDEX_URL" -r /tmp/torch.txt; \
    fi \
    && torch_have="$(python -c 'import importlib.metadata as m; print(m.version("torch"))' \
                     2>/dev/null || true)" \
    && if [[ "$torch_have" != *+cpu && "$ET_ALLOW_CUDA_TORCH" != 1 ]]; then \
        python -m pip install --no-cache-dir --quiet --dry-run --no-deps --ignore-installed \
            --report /tmp/torch.json -r /tmp/torch.txt \
        && torch_pick="$(python -c 'import json; print(json.load(open("/tmp/torch.json"))["install"][0]["metadata"]["version"])')" \
        && if [[ "$torch_pick" != *+cpu ]]; then \
            echo "pip would install torch $torch_pick (not a CPU build, multi-GB): pass" \
                 "--build-arg TORCH_INDEX_URL=<CPU-only index> or ET_ALLOW_CUDA_TORCH=1" >&2; \
            exit 1; \
        fi; \
    fi \
    && rm -f /tmp/torch.txt /tmp/torch.json \
    && python -m pip install --no-cache-dir -r requirements/base.txt -c requirements/lock-dev.txt

# --- 3. (no CMake include-path fix) -------------------------------------------------------
# bootstrap.sh step 3 rewrites include paths hard-coded in the PyPI ROS wheels' CMake files.
# apt ROS has no such paths, so there is nothing to fix here.

# --- 4. colcon build (bootstrap.sh step 4) ------------------------------------------------
COPY ros_ws/src ros_ws/src
# `python -m colcon` (the venv's python, not /usr/bin/colcon): colcon writes sys.executable into
# the console-script shebangs (lib/<pkg>/<node>), and the nodes need the venv (torch, pymunk).
# CMake's FindPython3 picks the venv too (VIRTUAL_ENV), so et_interfaces' Python extensions are
# built against the venv's numpy.
WORKDIR /ws/ros_ws
RUN source /opt/ros/jazzy/setup.bash \
    && python -m colcon build --base-paths src --symlink-install \
        --cmake-args -DBUILD_TESTING=OFF \
    && head -n 1 install/et_agent/lib/et_agent/agent_node | grep -qF "$ET_VENV/bin/python" \
    && rm -rf log
WORKDIR /ws
COPY scripts scripts
COPY policies policies
VOLUME ["/data"]
USER 10001:10001
ENTRYPOINT ["/usr/local/bin/et-entrypoint"]

# --- robot: the robot profile (scripts/bootstrap_robot.sh): agents, safety, server, recorder -
# Python 3.12 (Ubuntu 24.04's, as on a Jazzy robot) without torch, pymunk or matplotlib: the
# agents act through et_core.runtime (numpy). Same requirement and lock files as the pip path's
# robot profile; ROS from apt instead of requirements/robot-ros.txt.
FROM ros-deps AS robot
ENV ET_VENV=/opt/et-venv \
    PATH=/opt/et-venv/bin:$PATH \
    VIRTUAL_ENV=/opt/et-venv \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_INPUT=1 \
    ROS_LOG_DIR=/tmp/ros-log
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
RUN /usr/bin/python3 -m venv --system-site-packages "$ET_VENV"
WORKDIR /ws
COPY requirements/robot.txt requirements/lock-robot.txt requirements/
RUN python -m pip install --no-cache-dir -r requirements/robot.txt -c requirements/lock-robot.txt
COPY ros_ws/src ros_ws/src
WORKDIR /ws/ros_ws
# The robot profile's packages (bootstrap_robot.sh's PACKAGES; tests/test_docker.py keeps the
# two lists equal).
RUN source /opt/ros/jazzy/setup.bash \
    && python -m colcon build --base-paths src --symlink-install \
        --packages-select et_interfaces et_core et_ros et_agent et_server \
        --cmake-args -DBUILD_TESTING=OFF \
    && ! python -c "import torch" 2>/dev/null \
    && rm -rf log
WORKDIR /ws
COPY policies policies
VOLUME ["/data"]
USER 10001:10001
ENTRYPOINT ["/usr/local/bin/et-entrypoint"]
CMD ["bash", "-c", "echo 'Run one agent per robot, e.g.:'; echo '  ros2 run et_agent agent_node --ros-args -p policy:=/ws/policies/<name> -p agent_index:=<i> [-p task:=pushing] [-p robot_name:=robot_<i>]'; echo 'ROS discovery is loopback-only unless ET_DISCOVERY=subnet is set (see docs/docker.md).'"]

# --- sim-graph (default target): the orchestrator demo, as scripts/demo.sh -----------------
FROM build AS sim-graph
CMD ["python3", "scripts/run_graph.py", "--policy", "policies/pushing-event", "--episodes", "3", "--out", "/data/demo"]
