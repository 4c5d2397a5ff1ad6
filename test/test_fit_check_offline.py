"""The fit check through calibrate_bag on rendered sim bags (issue 29), no roscore: the paper sweep
with cam0 knocked by 360" after its 8th image is refused, calibration_failed.yaml naming the move and
the images around it and the verdict its advice; the same sweep clean is written and its fit check
passed; with solver.accept_misfit the knocked one is written, its verdict NOT TRUSTED with the misfit
first. (The same over 10 and 20 seeds, and the other faults: bench/fit_check_study.py.)"""
import os

import yaml

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def bag(tmp, name, *extra):
    out = tmp / (name + ".bag")
    rc, text = harness.run_offline(["/usr/bin/python3", os.path.join(ROOT, "scripts", "make_sim_bag.py"), "--plan",
                                    "paper", "--output", out, "--seed", "4", "--quiet"] + list(extra), 300, merge=True)
    assert rc == 0, text
    return out


def calibrate(tmp, name, bag_path, config=os.path.join(ROOT, "config", "solver.yaml")):
    out = tmp / name
    rc, text = harness.run_offline(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", bag_path, "--config",
                                    config, "--output", out, "--no-report"], 300, merge=True)
    return rc, text, out


def verdict_line(text):
    return [l for l in text.splitlines() if l.startswith("VERDICT:")][-1]


def test_a_knocked_camera_is_refused_with_its_cause_and_a_clean_sweep_passes(tmp_path):
    harness.require_built("turntable_calibration", "rig_sim")
    knocked = bag(tmp_path, "knocked", "--knock-camera", "cam0:8:0,360,0,0,0,0")
    rc, text, out = calibrate(tmp_path, "knocked", knocked)
    assert rc == 1, text
    assert not (out / "calibration.yaml").exists()
    failed = yaml.safe_load(open(out / "calibration_failed.yaml"))
    fit = failed["fit_check"]
    assert fit["passed"] is False
    cam0 = fit["cameras"]["cam0"]
    assert cam0["explanation"] in ("camera_moved", "camera_or_board_moved"), cam0
    assert "moved between" in cam0["causes"][0], cam0["causes"]
    assert cam0["pose_ratio"] > cam0["pose_ratio_limit"]
    assert "mount" in fit["advice"], fit["advice"]
    v = verdict_line(text)
    assert v.startswith("VERDICT: REFUSED, no calibration was written: the fit fails: cam0"), v
    assert "coverage plan" not in v and "image edges" not in v, v
    # Written on request: NOT TRUSTED, the misfit first.
    cfg = yaml.safe_load(open(os.path.join(ROOT, "config", "solver.yaml")))
    cfg["solver"]["accept_misfit"] = True
    accept = tmp_path / "accept.yaml"
    yaml.safe_dump(cfg, open(accept, "w"))
    rc, text, out = calibrate(tmp_path, "accepted", knocked, str(accept))
    assert rc == 0, text
    c = yaml.safe_load(open(out / "calibration.yaml"))
    assert c["fit_check"]["passed"] is False and c["warnings"][0].startswith("MISFIT"), c["warnings"][:1]
    assert verdict_line(text).startswith("VERDICT: NOT TRUSTED: the fit fails"), verdict_line(text)
    # The same sweep without the knock: written, every camera fits.
    rc, text, out = calibrate(tmp_path, "clean", bag(tmp_path, "clean"))
    assert rc == 0, text
    c = yaml.safe_load(open(out / "calibration.yaml"))
    assert c["fit_check"]["passed"] is True, c["fit_check"]
    for name, cam in c["fit_check"]["cameras"].items():
        assert cam["pose_ratio"] < cam["pose_ratio_limit"], (name, cam)
    assert "fit check: cam0 fits" in text and "fit check: cam1 fits" in text
