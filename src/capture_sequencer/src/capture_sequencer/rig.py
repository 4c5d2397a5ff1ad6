"""Deprecated: moved to sweep_planner.rig (issue 13). This old name is kept for code outside the
workspace that imports it (and so that an incremental build's installed copy of the old module is
replaced); it IS sweep_planner.rig, no copy. New code imports sweep_planner.rig."""
import sys
import warnings

from sweep_planner import rig as _moved

warnings.warn("capture_sequencer.rig moved to sweep_planner.rig", DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
