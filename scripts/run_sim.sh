#!/usr/bin/env bash
# The main job (README): installs what is missing, builds, then runs the simulated rig end to end.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "${ROOT}/scripts/setup.sh"
# shellcheck disable=SC1091
source "${ROOT}/scripts/env.sh"
exec rosrun turntable_calibration_core calibration_demo "$@"
