# regrasp on a native ROS 2 Jazzy install (Ubuntu 24.04 + /opt/ros/jazzy).
# ROS packages and numpy come from apt (rosdep); the venv (with system site packages)
# adds only what the distro lacks, pinned by scripts/requirements/python.txt and, for
# numpy and pin, scripts/native-constraints.txt. See docker/README.md.
#   docker build -f docker/Dockerfile -t regrasp .
#   docker run --rm -it --shm-size=1g regrasp make test
#   docker run --rm -it --shm-size=1g -v "$PWD/results:/ws/results" regrasp make demo
FROM ros:jazzy

ENV DEBIAN_FRONTEND=noninteractive MUJOCO_GL=egl
RUN apt-get update && apt-get install -y --no-install-recommends \
      python3-dev python3-venv python3-pip python3-numpy cmake g++ make \
      libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri libusb-1.0-0 libgomp1 \
      ros-jazzy-rosbag2-storage-mcap \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
# Dependencies first (cached layer): rosdep for the ROS packages named in package.xml.
COPY src/regrasp_interfaces/package.xml src/regrasp_interfaces/package.xml
COPY src/regrasp_common/package.xml src/regrasp_common/package.xml
COPY src/regrasp_sim/package.xml src/regrasp_sim/package.xml
COPY src/regrasp_perception/package.xml src/regrasp_perception/package.xml
COPY src/regrasp_planner/package.xml src/regrasp_planner/package.xml
COPY src/regrasp_executive/package.xml src/regrasp_executive/package.xml
RUN apt-get update && (rosdep update || true) \
    && rosdep install --from-paths src --ignore-src -y --skip-keys "regrasp_interfaces regrasp_common regrasp_sim regrasp_perception regrasp_planner regrasp_executive" \
    && rm -rf /var/lib/apt/lists/*

# The venv before the sources (cached layer while only code changes).
COPY scripts/ scripts/
RUN bash scripts/setup.sh --no-build

COPY . /ws
# Sees /opt/ros/jazzy: builds against it with colcon run by the venv's Python, so the
# executables' shebang is the venv's.
RUN bash scripts/setup.sh \
    && head -1 install/regrasp_sim/lib/regrasp_sim/sim_node | grep -q "^#!/ws/.venv/bin/python" \
    && bash docker/entrypoint.sh python -c "import numpy, rclpy, pinocchio, mujoco, open3d, fcl, sensor_msgs.msg; assert numpy.__version__.startswith('1.')"
ENTRYPOINT ["/ws/docker/entrypoint.sh"]
CMD ["bash"]
