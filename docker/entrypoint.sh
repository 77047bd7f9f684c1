#!/usr/bin/env bash
# Every command in the image runs with ROS 2 Jazzy, the venv and the built overlay:
# scripts/env.sh sources /opt/ros/jazzy/setup.bash (native mode), activates the venv and
# sources install/local_setup.bash.
set -e
# shellcheck disable=SC1091
source /opt/ros/jazzy/setup.bash
# shellcheck disable=SC1091
source /ws/scripts/env.sh
exec "$@"
