#!/usr/bin/env bash
# The test command (README): installs what is missing, builds, and runs every test:
#   1. the C++ unit tests (gtest via colcon test / ctest), no ROS master;
#   2. the ROS-free Python unit tests of the packages (src/*/test/test_*.py, against the installed
#      workspace: no sys.path patching);
#   3. the launch-free pytest suites in test/ (nodes with a real roscore on a free port,
#      and the end-to-end simulated rig).
# Extra arguments go to pytest (e.g. -k driver).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case "${1:-}" in
  -h|--help)
    echo "usage: bash scripts/run_tests.sh [PYTEST_ARGS...]"
    echo "  installs the missing Debian packages, builds, then runs the C++ unit tests (colcon test),"
    echo "  the packages' Python unit tests (src/*/test) and the suites in test/ (real roscore)."
    echo "  PYTEST_ARGS go to pytest, e.g. -k 'readme or driver'."
    exit 0 ;;
esac
bash "${ROOT}/scripts/setup.sh"
# shellcheck disable=SC1091
source "${ROOT}/scripts/env.sh"
cd "${ROOT}"

echo "[tests] C++ unit tests"
colcon --log-base "${ROOT}/log" test --base-paths "${ROOT}/src" \
  --build-base "${ROOT}/build" --install-base "${ROOT}/install" --merge-install \
  --event-handlers console_cohesion- summary+ --ctest-args --output-on-failure
colcon test-result --test-result-base "${ROOT}/build" --verbose

echo "[tests] package unit tests (pytest, installed packages)"
mapfile -t PKG_TEST_DIRS < <(for d in "${ROOT}"/src/*/test; do
  if compgen -G "${d}/test_*.py" >/dev/null; then echo "${d}"; fi
done)
set +e
pkg_code=0
if [ "${#PKG_TEST_DIRS[@]}" -gt 0 ]; then
  # Run from a neutral folder so that only the installed modules are importable.
  (cd /tmp && /usr/bin/python3 -m pytest -p no:cacheprovider --import-mode=importlib -v \
    "${PKG_TEST_DIRS[@]}" "$@")
  pkg_code=$?
  if [ ${pkg_code} -eq 5 ]; then pkg_code=0; fi  # a -k filter selected none of them
fi

echo "[tests] node and end-to-end tests (pytest, real roscore)"
/usr/bin/python3 -m pytest -p no:cacheprovider -v --durations=25 "${ROOT}/test" "$@"
code=$?
set -e
if [ ${code} -eq 0 ]; then code=${pkg_code}; fi
exit ${code}
