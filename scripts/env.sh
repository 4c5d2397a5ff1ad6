#!/usr/bin/env bash
# Source this to use the built workspace: PATH with /usr/bin first, and the colcon install.
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:${PATH}
_TC_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
set +u
# shellcheck disable=SC1091
source "${_TC_ROOT}/install/setup.bash"

