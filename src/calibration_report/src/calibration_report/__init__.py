"""Report, exports and rviz markers of a turntable calibration result folder."""
