#!/usr/bin/env bash
# The main job (README): installs what is missing, builds, then runs the simulated rig end to end:
# roscore, sim turntable, sim cameras, calibration node and sequencer (the paper's sweep by
# default; --plan coverage, --plan planned --max-poses 32, --plan-file FILE: every plan the
# sequencer takes), then prints the calibration beside the sim truth. Arguments go to
# scripts/sim_rig.py (see --help).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# --help on a built workspace answers at once (no install or build step first).
help=false
for a in "$@"; do case "$a" in -h|--help) help=true ;; esac; done
if ! ${help} || [[ ! -f "${ROOT}/install/setup.bash" ]]; then
  bash "${ROOT}/scripts/setup.sh"
fi
# shellcheck disable=SC1091
source "${ROOT}/scripts/env.sh"
exec /usr/bin/python3 "${ROOT}/scripts/sim_rig.py" "$@"
