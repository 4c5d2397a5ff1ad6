"""The simulated rig end to end on a continuous sweep (issue 32): `scripts/sim_rig.py --plan
continuous` streams the sim cameras (each frame rendered over its exposure's motion, as fast as the
machine renders) while the sequencer sweeps the paper lattice's rows at constant speed; the live
calibration node takes the rows' frames from the sweep log under its load rule, pairs them at their
exposures' midpoints, and estimates each camera's clock offset in the joint solve. One camera's
clock is 20 ms ahead: it is estimated, not refused, and the result is checked against the truth."""
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from calibration_validation import sim_truth

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ARC = 180 / np.pi * 3600


@pytest.fixture(scope="module")
def continuous_run(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("sim_rig_continuous"))
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin:" + env.get("PATH", "")
    proc = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim_rig.py"), "--plan", "continuous",
                           "--camera-clock-offset", "cam1:0.02", "--output", out], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=600)
    return proc.returncode, proc.stdout.decode("utf-8", "replace"), out


def test_continuous_sweep_calibrates_the_sim_rig_and_its_camera_clock(continuous_run):
    code, text, out = continuous_run
    assert code == 0, text[-5000:]
    assert "row 8 of 8" in text and "DONE: all 8 rows swept" in text, text[-3000:]
    cal = yaml.safe_load(open(os.path.join(out, "results", "calibration.yaml")))
    for cam, true_offset in (("cam0", 0.0), ("cam1", 0.02)):
        c = cal["cameras"][cam]
        # frames taken at speed: far more than the paper plan's 16 per camera
        assert c["num_images"] > 16, c["num_images"]
        assert c["time_offset_estimated"] is True
        err = c["time_offset_s"] - true_offset
        assert abs(err) < 2e-4 and abs(err) < 4 * c["time_offset_sigma_s"] + 1e-5, (cam, c["time_offset_s"],
                                                                                c["time_offset_sigma_s"])
    world = os.path.join(out, "sim_world_continuous.yaml")
    _, rel = sim_truth.report(os.path.join(out, "results", "calibration.yaml"), world)
    a, b, _, dR, dt, rs, ts = rel[0]
    z = np.concatenate([dR / rs, dt / ts])
    assert np.all(np.abs(z) < 4.0), ("camera-to-camera error / sigma", z, dR * ARC, dt * 1e3)
    # the sigmas of a sweep: a few arcseconds and a tenth of a millimetre at most
    assert np.max(rs) * ARC < 10.0 and np.max(ts) * 1e3 < 0.3, (rs * ARC, ts * 1e3)
    assert "continuous plan: 8 rows" in text
    # the clock 20 ms ahead is reported as estimated, not refused
    m = re.search(r"cam1: clock offset estimated ([-+0-9.]+) ms \+- [0-9.]+ ms; the sim camera's clock is 20.000 ms", text)
    assert m and abs(float(m.group(1)) - 20.0) < 0.2, text[-3000:]
