"""Turntable driver: ROS-free backends (sim, ESP301 serial), configuration, settle supervision,
and the ROS node that wraps them (turntable_driver.node, the only module that imports rospy)."""
