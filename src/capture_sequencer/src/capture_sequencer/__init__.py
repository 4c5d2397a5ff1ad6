"""Capture sequencer: the rospy sequencer node (node.py) and its bag recording (bagio.py). The
grids it drives and their predicted uncertainty come from sweep_planner (planning, accuracy, rig)."""
