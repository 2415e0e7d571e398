# mrsus on a full ROS 2 Jazzy install: builds the workspace with colcon and runs the demo.
#
#   docker build -f docker/Dockerfile -t mrsus .
#   docker run --rm -v "$PWD/results:/mrsus/results" mrsus            # make demo
#   docker run --rm mrsus make test                                     # the test suite
#   docker run --rm -it mrsus bash -lc 'ros2 launch mr_suspension_control mrsus.launch.py'
#
# ROS (rclpy, Fast DDS, the message packages, ros2 CLI, launch) comes from apt here,
# not from PyPI; the rest of requirements.txt goes into a venv that also sees the
# system site-packages, created where scripts/env.sh expects it (/mrsus/.venv), so the
# Makefile targets work unchanged. torch is the CPU build.
FROM ros:jazzy

ARG TORCH_INDEX=https://download.pytorch.org/whl/cpu
ENV DEBIAN_FRONTEND=noninteractive \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1 \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    ROS_DOMAIN_ID=42 \
    MPLBACKEND=Agg

SHELL ["/bin/bash", "-o", "pipefail", "-c"]

RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      python3-venv python3-pip make \
      ros-jazzy-rclpy ros-jazzy-rmw-fastrtps-cpp ros-jazzy-common-interfaces \
      ros-jazzy-diagnostic-msgs ros-jazzy-rosgraph-msgs ros-jazzy-ament-index-python \
      ros-jazzy-launch ros-jazzy-launch-ros ros-jazzy-ros2run ros-jazzy-ros2launch \
      ros-jazzy-ros2cli \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /mrsus

# Python dependencies first (cached layer): everything in requirements.txt but the
# PyPI builds of ROS (apt provides them) and torch (the CPU wheel index below).
COPY requirements.txt ./
RUN python3 -m venv --system-site-packages .venv \
 && . .venv/bin/activate \
 && grep -v -E '^(ros-jazzy-|torch==)' requirements.txt > /tmp/requirements.docker.txt \
 && pip install --index-url "$TORCH_INDEX" torch \
 && pip install -r /tmp/requirements.docker.txt \
 && touch .venv/.installed

# The project (only what the build and the targets use; no local venv or build dirs).
COPY Makefile ./
COPY scripts ./scripts
COPY ros2_ws/src ./ros2_ws/src
COPY tests ./tests
COPY benchmarks ./benchmarks

# colcon from the venv, so the console scripts run the venv's Python; then the stamps
# the Makefile checks, so `make demo` does not reinstall.
RUN . /opt/ros/jazzy/setup.bash \
 && touch .venv/.installed \
 && make setup \
 && . scripts/env.sh \
 && python -c "import rclpy, numba, skfuzzy, mcap_ros2, rosbags; print('imports ok')"

# Console scripts of the workspace (ros2 run layout) on PATH as well.
ENV PATH=/mrsus/ros2_ws/install/mr_suspension_control/lib/mr_suspension_control:/mrsus/ros2_ws/install/mr_damper_plant/lib/mr_damper_plant:/mrsus/ros2_ws/install/mr_inverse_model/lib/mr_inverse_model:$PATH

# Every process of the container sources ROS and the workspace.
RUN printf '%s\n' '. /opt/ros/jazzy/setup.bash' 'cd /mrsus && . scripts/env.sh' >> /root/.bashrc
ENTRYPOINT ["/bin/bash", "-c", ". /opt/ros/jazzy/setup.bash && cd /mrsus && . scripts/env.sh && exec \"$@\"", "--"]
CMD ["make", "demo"]
