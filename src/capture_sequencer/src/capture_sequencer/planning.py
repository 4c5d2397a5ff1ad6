"""Deprecated: moved to sweep_planner.planning (issue 13). This old name is kept for code outside the
workspace that imports it (and so that an incremental build's installed copy of the old module is
replaced); it IS sweep_planner.planning, no copy. New code imports sweep_planner.planning."""
import sys
import warnings

from sweep_planner import planning as _moved

warnings.warn("capture_sequencer.planning moved to sweep_planner.planning", DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
