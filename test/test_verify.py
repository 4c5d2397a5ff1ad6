"""Re-verification (issue 17): the verification plan, `calibrate_bag --verify`, verification.yaml.
No roscore: the bags come from make_sim_bag.

    source /path/to/install/setup.bash
    /usr/bin/python3 -m pytest -p no:cacheprovider test/test_verify.py

The stored calibration is the sim truth written as a calibration.yaml (so that "unchanged" is
exactly unchanged); the verification bags are rendered by rig_sim over the sequencer's `--plan
verify`, one with nothing changed and one with cam1 knocked by --change-camera. Bad input (a
calibration of other cameras, of another image size, another board) must give a clear message and
no verdict.
"""
import os

import pytest
import turntable_calibration_files
import yaml

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = "/usr/bin/python3"
MAKE_BAG = os.path.join(ROOT, "scripts", "make_sim_bag.py")
TIMEOUT = 180


def run(cmd, timeout=TIMEOUT):
    return harness.run_offline(cmd, timeout)


def config(path, square=0.05):
    open(path, "w").write("\n".join([
        "board:", "  inner_corners: [9, 6]", "  square_size: %g" % square,
        "turntable:", "  joint_states_topic: /turntable/joint_states",
        "  outer_joint: turntable_outer", "  inner_joint: turntable_inner", "cameras:",
        "  - name: cam0", "    image_topic: /cam0/image_raw",
        "  - name: cam1", "    image_topic: /cam1/image_raw"]) + "\n")
    return path


def truth_as_calibration(truth_path, out, rename=None, width=None):
    """The sim truth's cameras and turntable as a calibration.yaml (the contract keys)."""
    t = yaml.safe_load(open(truth_path))
    cams = {}
    for name, c in t["cameras"].items():
        c = dict(c)
        if width:
            c["image_width"], c["image_height"] = width
        cams[(rename or {}).get(name, name)] = c
    tt = t.get("turntable") or {}
    parts = {"non_orthogonality": "non_orthogonality_rad", "axis_offset": "axis_offset_m",
             "outer_scale": "outer_scale", "inner_scale": "inner_scale"}
    doc = {"turntable_frame": "turntable_platform", "cameras": cams,
           "turntable": {k: {"value": float(tt[v])} for k, v in parts.items() if v in tt},
           "boards": [{"name": "board0", "inner_corners": [9, 6], "square_size": 0.05,
                       "T_base_board": t["board"]["T_base_board"]}],
           "sigma0_px": 0.06}
    open(out, "w").write(yaml.safe_dump(doc))
    return out


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    rc, _, _ = run(["rospack", "find", "rig_sim"])
    assert rc == 0, "rig_sim (make_sim_bag) is not in the sourced workspace: build it and source install/setup.bash"
    d = tmp_path_factory.mktemp("verify")
    # The truth: one rendered pose is enough to write it.
    rc, so, se = run([PY, MAKE_BAG, "--plan", "paper", "--limit", "1", "--output", d / "one.bag",
                      "--truth", d / "truth.yaml", "--quiet"])
    assert rc == 0, se
    cal = truth_as_calibration(d / "truth.yaml", d / "calibration.yaml")
    bags = {}
    for name, extra in (("unchanged", []), ("knocked", ["--change-camera", "cam1:60,-40,0,0,0,0"])):
        rc, so, se = run([PY, MAKE_BAG, "--plan", "verify", "--calibration", cal, "--output", d / (name + ".bag"),
                          "--seed", 5, "--quiet"] + extra)
        assert rc == 0, "make_sim_bag --plan verify failed:\n%s\n%s" % (so, se)
        bags[name] = d / (name + ".bag")
    return {"dir": d, "calibration": cal, "bags": bags, "config": config(d / "config.yaml"), "plan_log": se}


def verify(sim, bag, out, cal=None, cfg=None, extra=()):
    return run(["rosrun", "turntable_calibration", "calibrate_bag", "--verify", cal or sim["calibration"],
                "--bag", bag, "--config", cfg or sim["config"], "--output", out] + list(extra))


def test_verification_plan_prints_the_minimum_detectable_change_and_fits_in_a_minute(sim):
    log = sim["plan_log"]
    assert "minimum detectable change" in log, log
    assert "verification plan:" in log
    secs = float(log.split("about ")[1].split(" s of turntable time")[0])
    assert secs <= 60.0, log
    for cam in ("cam0", "cam1"):
        line = [l for l in log.splitlines() if l.strip().startswith(cam)][0]
        rot = float(line.split("rotation ")[1].split(" arcsec")[0])
        shift = float(line.split("shift ")[1].split(" mm")[0])
        assert 0 < rot <= 20.0 and 0 < shift <= 0.1, line


def test_unchanged_rig_is_verified_unchanged(sim):
    out = sim["dir"] / "out_unchanged"
    rc, so, se = verify(sim, sim["bags"]["unchanged"], out)
    assert rc == 0, "%s\n%s" % (so, se)
    v = turntable_calibration_files.read_verification(str(out))
    assert os.path.samefile(v.calibration, sim["calibration"])
    assert [c.verdict for c in v.cameras] == ["unchanged", "unchanged"], so
    for c in v.cameras:
        assert c.statistic < c.threshold
        assert c.rotation_change_arcsec < 3 * c.rotation_change_sigma_arcsec + 1e-9
        assert c.num_images >= 3
    assert "RESULT: every verified camera is unchanged" in so


def test_knocked_camera_is_flagged_with_its_change_and_a_nonzero_exit(sim):
    out = sim["dir"] / "out_knocked"
    rc, so, se = verify(sim, sim["bags"]["knocked"], out)
    assert rc == 4, "%s\n%s" % (so, se)
    v = turntable_calibration_files.read_verification(str(out / "verification.yaml"))
    assert v.camera("cam1").verdict == "changed"
    assert v.camera("cam0").verdict == "unchanged"
    c1 = v.camera("cam1")
    true_arcsec = (60.0 ** 2 + 40.0 ** 2) ** 0.5
    assert abs(c1.rotation_change_arcsec - true_arcsec) <= 3 * c1.rotation_change_sigma_arcsec, so
    assert abs(c1.rotation_arcsec[0] - 60.0) <= 3 * c1.rotation_sigma_arcsec[0] + 1.0
    assert "CHANGED" in so and "a camera changed" in so
    raw = yaml.safe_load(open(str(out / "verification.yaml")))
    for key in ("verdict", "statistic", "threshold", "rotation_change_arcsec", "rotation_change_sigma_arcsec",
                "translation_change_mm", "translation_change_sigma_mm"):
        assert key in raw["cameras"]["cam1"], key


def test_calibration_of_other_cameras_gives_a_clear_message_and_no_verdict(sim, tmp_path):
    cal = truth_as_calibration(sim["dir"] / "truth.yaml", tmp_path / "other.yaml", rename={"cam1": "left"})
    rc, so, se = verify(sim, sim["bags"]["unchanged"], tmp_path / "out", cal=cal)
    assert rc == 1, se
    assert "cannot verify" in se and "cam1" in se and "left" in se, se
    assert not (tmp_path / "out" / "verification.yaml").exists()


def test_calibration_of_another_image_size_gives_a_clear_message_and_no_verdict(sim, tmp_path):
    cal = truth_as_calibration(sim["dir"] / "truth.yaml", tmp_path / "binned.yaml", width=(960, 540))
    rc, so, se = verify(sim, sim["bags"]["unchanged"], tmp_path / "out", cal=cal)
    assert rc == 1, se
    assert "960x540" in se and "1920x1080" in se, se
    assert not (tmp_path / "out" / "verification.yaml").exists()


def test_a_different_board_gives_a_clear_message_and_no_verdict(sim, tmp_path):
    cfg = config(tmp_path / "config40.yaml", square=0.04)
    rc, so, se = verify(sim, sim["bags"]["unchanged"], tmp_path / "out", cfg=cfg)
    assert rc == 1, se
    assert "40 mm" in se and "50 mm" in se, se
    assert not (tmp_path / "out" / "verification.yaml").exists()


def test_bad_false_alarm_rate_is_refused(sim, tmp_path):
    rc, so, se = verify(sim, sim["bags"]["unchanged"], tmp_path / "out", extra=["--false-alarm-rate", "2"])
    assert rc == 2 and "--false-alarm-rate" in se, se


def test_plan_verify_refuses_a_calibration_of_other_cameras(sim, tmp_path):
    cal = truth_as_calibration(sim["dir"] / "truth.yaml", tmp_path / "other.yaml", rename={"cam1": "left"})
    rc, so, se = run(["rosrun", "capture_sequencer", "sequencer", "--plan", "verify", "--calibration", cal,
                      "--rig", os.path.join(ROOT, "config", "rig_nominal.yaml"), "--dry-run"])
    assert rc != 0
    assert "left" in se and "cam1" in se, se


def test_report_of_a_verification_folder_shows_the_verdicts(sim):
    out = sim["dir"] / "out_knocked"
    if not (out / "verification.yaml").exists():
        rc, so, se = verify(sim, sim["bags"]["knocked"], out)
        assert rc == 4, se
    rc, so, se = run(["rosrun", "calibration_report", "calibration_report", out])
    assert rc == 0, se
    assert "VERDICT: NOT TRUSTED: cam1 changed since" in se.strip().splitlines()[-1], se
    page = open(str(out / "report" / "index.html")).read()
    assert "Re-verification" in page
    assert "Changed since the calibration:</b> cam1" in page
    assert "unchanged" in page
