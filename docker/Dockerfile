# regrasp on a native ROS 2 Jazzy install (Ubuntu 24.04 + /opt/ros/jazzy).
# ROS packages come from apt via rosdep; the rest from PyPI with the same pins
# as the wheel environment (scripts/requirements/python.txt).
#   docker build -f docker/Dockerfile -t regrasp .
#   docker run --rm -it regrasp make test
#   docker run --rm -it -v $PWD/results:/ws/results regrasp make demo
FROM ros:jazzy

ENV DEBIAN_FRONTEND=noninteractive PIP_BREAK_SYSTEM_PACKAGES=1 MUJOCO_GL=egl
RUN apt-get update && apt-get install -y --no-install-recommends \
      python3-dev python3-venv python3-pip cmake g++ make \
      libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri libusb-1.0-0 libgomp1 \
      ros-jazzy-rosbag2-storage-mcap \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
# Dependencies first (cached layer): rosdep for ROS packages named in package.xml.
COPY src/regrasp_interfaces/package.xml src/regrasp_interfaces/package.xml
COPY src/regrasp_sim/package.xml src/regrasp_sim/package.xml
COPY src/regrasp_perception/package.xml src/regrasp_perception/package.xml
COPY src/regrasp_planner/package.xml src/regrasp_planner/package.xml
COPY src/regrasp_executive/package.xml src/regrasp_executive/package.xml
RUN apt-get update && (rosdep update || true) \
    && rosdep install --from-paths src --ignore-src -y --skip-keys "regrasp_interfaces regrasp_sim regrasp_perception regrasp_planner regrasp_executive" \
    && rm -rf /var/lib/apt/lists/*

COPY . /ws
# scripts/setup.sh sees /opt/ros/jazzy and builds against it (venv with system site packages).
RUN bash scripts/setup.sh
CMD ["bash"]
