"""The calibration result files, read in Python (the C++ twin: turntable_calibration_io).

    from turntable_calibration_files import ResultFolder, load_calibration, load_observations, load_truth

- ResultFolder(DIR): calibration.yaml (contract + extensions), observations.yaml, residuals.yaml;
  CalibrationFailed / FailedFolder for a folder with calibration_failed.yaml;
- load_calibration(path): one calibration.yaml (the same Camera objects, every camera or an error);
- load_observations(path): observations.yaml as a dict with numpy corners;
- load_truth(path): the sim truth written by `make_sim_bag --truth`;
- read_verification(path): verification.yaml (Verification, VerifiedCamera per camera);
- FitCheck: the goodness-of-fit check every result file carries under `fit_check` (`.fit_check`);
- yaml_keys: the key-path validator (Checker) every Python config reader uses.
Errors are ResultFolderError (a ValueError) naming the file and the key.
"""
from .results import (Board, Camera, CameraTiming, CalibrationFailed, CalibrationFile, Estimate, FailedFolder, FitCheck,  # noqa: F401
                      ObservedCamera, Relative, ResultFolder, ResultFolderError, Truth, load_calibration,
                      Verification, VerifiedCamera, load_observations, load_truth, read_verification)
from . import yaml_keys  # noqa: F401
