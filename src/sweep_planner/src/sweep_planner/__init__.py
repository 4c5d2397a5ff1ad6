"""Sweep planner: the turntable grid (paper, coverage, planned for accuracy) and its predicted
uncertainty, ROS-free. planning (grids), accuracy (the predictor through the core's binding),
rig (the nominal rig description), plan_sweep (the command line)."""
