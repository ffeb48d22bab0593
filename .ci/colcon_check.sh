#!/usr/bin/env bash
# Build the workspace with colcon (from PyPI, no ROS 2) and run --help on every executable.
set -euo pipefail
top=$(pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source .venv/bin/activate
colcon --log-base "$work/log" build --base-paths ros2_ws/src \
  --build-base "$work/build" --install-base "$work/install" >"$work/colcon.out" 2>&1 \
  || { cat "$work/colcon.out"; exit 1; }
set +u
source "$work/install/setup.bash"
set -u
count=0
for exe in "$work"/install/*/lib/*/*; do
  [ -f "$exe" ] && [ -x "$exe" ] || continue  # lib/<pkg>/<exe>, not lib/python3.x
  "$exe" --help >/dev/null || { echo "colcon-check: $exe --help failed"; exit 1; }
  count=$((count + 1))
done
[ "$count" -gt 0 ] || { echo "colcon-check: no executables installed"; exit 1; }
echo "colcon-check: built $(find "$work/install" -mindepth 1 -maxdepth 1 -type d | wc -l) packages, $count executables ran --help"
