#!/usr/bin/env bash
# The optional ROS 2 (kilted) part of the project's .venv: the pinned wheels of
# requirements-ros2.txt, then tf2_msgs (no wheel exists) generated from scripts/ros2/tf2_msgs
# with cmake into the venv. Needs Python 3.11 (the wheels are cp311), gcc/g++ and make.
# Idempotent: a stamp file skips everything when nothing changed. EGM_ROS2=0 skips it.
# usage: scripts/setup_ros2.sh [VENV]   (default .venv)
set -euo pipefail
cd "$(dirname "$0")/.."
V=$(realpath "${1:-.venv}")
PY="$V/bin/python"
if [ "${EGM_ROS2:-1}" = "0" ]; then
  echo "setup_ros2: skipped (EGM_ROS2=0)"; exit 0
fi
if [ "$("$PY" -c 'import sys;print("%d.%d" % sys.version_info[:2])')" != "3.11" ]; then
  echo "setup_ros2: skipped (the ROS 2 wheels need Python 3.11; this venv has another)"; exit 0
fi
if ! command -v g++ >/dev/null || ! command -v make >/dev/null; then
  echo "setup_ros2: skipped (g++ and make are needed to build tf2_msgs)"; exit 0
fi
stamp="$V/.ros2-installed"
if [ -f "$stamp" ] && [ ! requirements-ros2.txt -nt "$stamp" ] \
  && [ ! scripts/setup_ros2.sh -nt "$stamp" ] \
  && "$PY" -c "import rclpy, tf2_msgs.msg" 2>/dev/null; then
  exit 0
fi
echo "setup_ros2: installing the ROS 2 wheels and building tf2_msgs into $V"
"$PY" -m pip install --quiet -r requirements-ros2.txt
# The wheels' CMake exports name the include folders of the machine they were built on.
PYINC=$("$PY" -c "import sysconfig;print(sysconfig.get_paths()['include'])")
NPINC=$("$PY" -c "import numpy;print(numpy.get_include())")
{ grep -rl /opt/python/cp311-cp311 "$V"/share/*/cmake/ 2>/dev/null || true; } | xargs -r sed -i \
  -e "s#/opt/python/cp311-cp311/include/python3.11#$PYINC#g" \
  -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$NPINC#g"
B=$(mktemp -d)
trap 'rm -rf "$B"' EXIT
export PATH="$V/bin:$PATH" AMENT_PREFIX_PATH="$V"
if ! { cmake -S scripts/ros2/tf2_msgs -B "$B" -DCMAKE_INSTALL_PREFIX="$V" -DCMAKE_PREFIX_PATH="$V" \
  -DPython3_EXECUTABLE="$PY" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
  && cmake --build "$B" -j"$(nproc)" && cmake --install "$B"; } >"$B/log" 2>&1; then
  tail -30 "$B/log" >&2; echo "setup_ros2: building tf2_msgs failed" >&2; exit 1
fi
"$PY" -c "import rclpy; from tf2_msgs.msg import TFMessage; TFMessage()"
touch "$stamp"
