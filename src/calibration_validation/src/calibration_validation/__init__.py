"""calibration_validation's Python side: a calibration against the sim truth (sim_truth)."""
