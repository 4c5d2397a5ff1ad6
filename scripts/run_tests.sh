#!/usr/bin/env bash
# The test command (README): installs what is missing, builds, and runs every test:
#   1. the C++ unit tests (gtest via colcon test / ctest), no ROS master;
#   2. the launch-free pytest suites in test/ (nodes with a real roscore on a free port,
#      and the end-to-end simulated rig).
# Extra arguments go to pytest (e.g. -k driver).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "${ROOT}/scripts/setup.sh"
# shellcheck disable=SC1091
source "${ROOT}/scripts/env.sh"
cd "${ROOT}"

echo "[tests] C++ unit tests"
colcon --log-base "${ROOT}/log" test --base-paths "${ROOT}/src" \
  --build-base "${ROOT}/build" --install-base "${ROOT}/install" --merge-install \
  --event-handlers console_cohesion- summary+ --ctest-args --output-on-failure
colcon test-result --test-result-base "${ROOT}/build" --verbose

echo "[tests] node and end-to-end tests (pytest, real roscore)"
set +e
/usr/bin/python3 -m pytest -p no:cacheprovider -v "${ROOT}/test" "$@"
code=$?
set -e
exit ${code}
