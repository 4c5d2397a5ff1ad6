"""Launch-free bring-up: roscore on a free port and nodes as processes (rig_bringup.processes)."""
