#!/usr/bin/env bash
# Build the ROS 2 interface packages under ros2/ straight into the ROS venv (the venv root is the
# ament prefix of the ros-jazzy-* wheels), so nothing needs sourcing or env vars at run time.
# Usage: ros2/scripts/build_interfaces.sh VENV BUILD_DIR
# The recipe and its pitfalls: ../shared/ros2/README.md (same steps, INSTALL_INTO_VENV=1 variant).
set -euo pipefail
VENV=$(realpath "$1")
BUILD=$(realpath -m "$2")
HERE=$(cd "$(dirname "$0")/.." && pwd)   # ros2/
PKGS=(tf2_msgs ros2_aruco_interfaces_compat nav2_msgs_compat amrdock_interfaces)
LOG=$BUILD/build.log
mkdir -p "$BUILD"
: > "$LOG"

# Pitfall 2: the message wheels' exported CMake targets carry the wheel build host's include
# dirs (/opt/python/cp311-cp311/...); point them at this venv's Python and numpy (idempotent).
PYINC=$("$VENV/bin/python" -c 'import sysconfig;print(sysconfig.get_paths()["include"])')
NPINC=$("$VENV/bin/python" -c 'import numpy;print(numpy.get_include())')
[ -f "$PYINC/Python.h" ] || { echo "no Python.h in $PYINC: install python3-dev"; exit 1; }
files=$(grep -rl '/opt/python/cp3' "$VENV"/share/*/cmake/ 2>/dev/null || true)
if [ -n "$files" ]; then
  echo "$files" | xargs sed -i -E \
    -e "s#/opt/python/cp3[0-9]+-cp3[0-9]+/include/python3\.[0-9]+#${PYINC}#g" \
    -e "s#/opt/python/cp3[0-9]+-cp3[0-9]+/lib/python3\.[0-9]+/site-packages/numpy/_core/include#${NPINC}#g"
fi

# Pitfall 3: type supports are found through the ament index -> AMENT_PREFIX_PATH is required.
export PATH="$VENV/bin:$PATH" VIRTUAL_ENV="$VENV" CMAKE_PREFIX_PATH="$VENV" AMENT_PREFIX_PATH="$VENV"
unset PYTHONPATH
CMARGS=(-DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VENV/bin/python3"
        -DCMAKE_INSTALL_PREFIX="$VENV")
for pkg in "${PKGS[@]}"; do
  t0=$(date +%s)
  rm -rf "${BUILD:?}/$pkg"
  { cmake -S "$HERE/$pkg" -B "$BUILD/$pkg" "${CMARGS[@]}" \
    && cmake --build "$BUILD/$pkg" -j"$(nproc)" \
    && cmake --install "$BUILD/$pkg"; } >> "$LOG" 2>&1 || { tail -60 "$LOG"; echo "building $pkg failed (log: $LOG)"; exit 1; }
  echo "built $pkg in $(( $(date +%s) - t0 )) s"
done
