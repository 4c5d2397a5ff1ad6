#!/usr/bin/env bash
# The paper's validation (Xu et al. 2019, Tables 2 and 3) re-run in simulation (issue 6): prints the
# tables. Needs the workspace built (calibration_validation) and its setup sourced, or run after
# scripts/env.sh. Extra arguments go to the tool:
#   --grid coverage|paper   --out DIR   --turntable-calibration DIR/calibration.yaml   --config FILE
# Exit status 0 when the issue's target is met, 3 when not.
set -eo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:${PATH}
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
exec rosrun calibration_validation paper_validation --sim-world "${ROOT}/config/sim_world.yaml" \
  --config "${ROOT}/config/validation_sim.yaml" "$@"
