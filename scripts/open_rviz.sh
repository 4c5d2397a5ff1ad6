#!/usr/bin/env bash
# Opens rviz with config/turntable_calibration.rviz (fixed frame turntable_base; tf, the rig markers
# of rig_markers, the calibration node's debug image). Launch-free; a ROS master must be running.
#
#   scripts/open_rviz.sh                 rviz only (the calibration node and rig_markers run elsewhere)
#   scripts/open_rviz.sh RESULT_DIR      also starts rig_markers on RESULT_DIR/calibration.yaml
#                                        (reloaded when it changes); add --tf to let it broadcast
#                                        turntable_platform -> camN when no calibration node runs,
#                                        --offline for that and turntable_base -> turntable_platform
#                                        at zero angles when no turntable driver runs either
# Extra arguments after -- go to rviz. rig_markers is stopped when rviz exits.
set -eo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:${PATH}
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CONFIG="${ROOT}/config/turntable_calibration.rviz"
if ! command -v rosrun >/dev/null || ! rospack find calibration_report >/dev/null 2>&1; then
  if [[ -f "${ROOT}/install/setup.bash" ]]; then
    # shellcheck disable=SC1091
    source "${ROOT}/install/setup.bash"
  fi
fi
result="" tf=false offline=false rviz_args=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --tf) tf=true ;;
    --offline) tf=true; offline=true ;;
    --) shift; rviz_args=("$@"); break ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) result="$1" ;;
  esac
  shift
done
markers_pid=""
cleanup() { [[ -n "${markers_pid}" ]] && kill "${markers_pid}" 2>/dev/null || true; }
trap cleanup EXIT
if [[ -n "${result}" ]]; then
  extra=()
  ${offline} && extra=("_turntable_pose_deg:=[0.0, 0.0]")
  rosrun calibration_report rig_markers "_calibration:=$(readlink -f "${result}")" "_publish_tf:=${tf}" "${extra[@]}" &
  markers_pid=$!
fi
rosrun rviz rviz -d "${CONFIG}" "${rviz_args[@]}"
