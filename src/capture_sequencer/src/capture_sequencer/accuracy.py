"""Deprecated: moved to sweep_planner.accuracy (issue 13). This old name is kept for code outside the
workspace that imports it (and so that an incremental build's installed copy of the old module is
replaced); it IS sweep_planner.accuracy, no copy. New code imports sweep_planner.accuracy."""
import sys
import warnings

from sweep_planner import accuracy as _moved

warnings.warn("capture_sequencer.accuracy moved to sweep_planner.accuracy", DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
