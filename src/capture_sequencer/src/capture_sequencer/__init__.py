"""Capture sequencer: grid planning (ROS-free) and the sequencer node."""
