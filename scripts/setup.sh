#!/usr/bin/env bash
# Sets the workspace up on a fresh Debian bookworm machine, idempotently:
#   1. installs whichever packages of scripts/debian-packages.txt are missing (apt-get),
#   2. builds every package under src/ with colcon (Release).
# Sourced by scripts/run_sim.sh and scripts/run_tests.sh; safe to run again and again.
set -euo pipefail
case "${1:-}" in -h|--help) sed -n '2,5p' "$0"; exit 0 ;; esac
# Debian's ROS lives in /usr; a pyenv python first on PATH cannot import catkin_pkg or rospy.
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:${PATH}
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

mapfile -t WANTED < <(grep -v '^[[:space:]]*#' "${ROOT}/scripts/debian-packages.txt" | awk 'NF {print $1}')
MISSING=()
for p in "${WANTED[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    MISSING+=("$p")
  fi
done
if [ "${#MISSING[@]}" -gt 0 ]; then
  echo "[setup] installing ${#MISSING[@]} missing Debian packages: ${MISSING[*]}"
  SUDO=""
  if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update
  $SUDO apt-get install -y --no-install-recommends "${MISSING[@]}"
fi

cd "${ROOT}"
echo "[setup] building the workspace (colcon, Release)"
# Debian's colcon 0.12: build every catkin package in src/, merged install for a short PATH.
export MAKEFLAGS="-j$(nproc)"
# ccache (scripts/debian-packages.txt): a rebuild, or a build of another checkout of the same code
# (CI's clean checkout), compiles only what changed. Paths are hashed relative to the checkout.
# TC_NO_CCACHE=1 builds without it.
LAUNCHER=()
if [ -z "${TC_NO_CCACHE:-}" ] && command -v ccache >/dev/null 2>&1; then
  export CCACHE_BASEDIR="${ROOT}"
  LAUNCHER=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
colcon --log-base "${ROOT}/log" build --base-paths "${ROOT}/src" \
  --build-base "${ROOT}/build" --install-base "${ROOT}/install" \
  --merge-install --event-handlers console_cohesion- summary+ \
  --cmake-args -DCMAKE_BUILD_TYPE=Release -DCATKIN_ENABLE_TESTING=ON "${LAUNCHER[@]}" ${COLCON_CMAKE_ARGS:-}
