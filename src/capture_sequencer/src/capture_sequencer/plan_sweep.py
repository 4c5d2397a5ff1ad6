"""Deprecated: moved to sweep_planner.plan_sweep (issue 13). This old name is kept for code outside the
workspace that imports it (and so that an incremental build's installed copy of the old module is
replaced); it IS sweep_planner.plan_sweep, no copy. New code imports sweep_planner.plan_sweep."""
import sys
import warnings

from sweep_planner import plan_sweep as _moved

warnings.warn("capture_sequencer.plan_sweep moved to sweep_planner.plan_sweep", DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
