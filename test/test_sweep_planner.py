"""Planning the sweep for accuracy (issue 9): the predictor through the planner, the sequencer's dry
run, plan files, and the report's predicted-against-obtained table. ROS-free (no roscore); needs
the core's binding turntable_calibration_py (the predictor in-process) built and the workspace sourced."""
import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = [os.path.join(ROOT, "src", "capture_sequencer", "src"), os.path.join(ROOT, "src", "calibration_report", "src")]
for p in SRC:
    sys.path.insert(0, p)

from capture_sequencer import accuracy  # noqa: E402
from capture_sequencer.planning import make_plan  # noqa: E402
from capture_sequencer.rig import load_rig  # noqa: E402

RIG = os.path.join(ROOT, "config", "rig_nominal.yaml")


@pytest.fixture(scope="module")
def rig():
    import turntable_calibration_py  # noqa: F401  fails loudly (no skip) when the binding is not built and sourced
    return load_rig(RIG)


@pytest.fixture(scope="module")
def paper_pred(rig):
    return accuracy.predict_plan(rig, make_plan(rig, "paper"))


def run_py(module_main, *args, timeout=100):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(SRC + [env.get("PYTHONPATH", "")])
    code = "import sys; from %s import main; sys.exit(main(sys.argv%s))" % (
        module_main, "" if module_main.endswith("node") else "[1:]")
    return subprocess.run([sys.executable, "-c", code] + list(args), env=env, capture_output=True, text=True,
                          timeout=timeout, cwd="/")


def test_paper_prediction_is_the_known_weak_grid(rig, paper_pred):
    # Issue 4's independent estimate for the paper's 4x4 grid at 0.05 px: ~85 arcsec and ~1.4 mm.
    r, t = accuracy._worst(paper_pred)
    assert paper_pred["usable"]
    assert 40 < r < 130 and 0.8 < t < 2.2, (r, t)


def test_coverage_plan_predicts_at_least_three_times_better(rig, paper_pred):
    cov = accuracy.predict_plan(rig, make_plan(rig, "coverage"), method="information")
    (rp, tp), (rc, tc) = accuracy._worst(paper_pred), accuracy._worst(cov)
    assert rc * 3 < rp and tc * 3 < tp, (rp, tp, rc, tc)


def test_planner_meets_a_reachable_target_with_fewer_poses(rig, paper_pred):
    rp, tp = accuracy._worst(paper_pred)
    tr, tt = rp / 3.0, tp / 3.0  # three times better than the paper
    ap = accuracy.plan_for_accuracy(rig, tr, tt, with_advice=False)
    assert ap.met and ap.reachable
    r, t = accuracy._worst(ap.prediction)  # the core's covariance on the chosen grid
    assert r <= tr * 1.01 and t <= tt * 1.01, (r, t, tr, tt)
    n = len(ap.plan.poses())
    assert n < len(make_plan(rig, "coverage").poses()) / 2, n
    assert all(rig.outer_limits[0] <= p.outer <= rig.outer_limits[1] for p in ap.plan.poses())
    assert set(p.camera for p in ap.plan.poses()) == set(rig.cameras)
    assert "met with %d poses" % n in ap.messages[0]


def test_budget_gives_best_accuracy_within_it(rig, paper_pred):
    ap = accuracy.plan_for_accuracy(rig, max_poses=32)
    assert len(ap.plan.poses()) == 32
    r, t = accuracy._worst(ap.prediction)
    rp, tp = accuracy._worst(paper_pred)
    assert r < rp / 2 and t < tp / 2, "with the paper's 32 poses the planned grid should beat it well"


def test_unreachable_target_is_reported_with_a_quantified_suggestion():
    out = run_py("capture_sequencer.plan_sweep", "--rig", RIG, "--target-rotation-arcsec", "10",
                 "--target-translation-mm", "0.1", "--quiet", timeout=110)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "CANNOT be met with the board at 0.90 m" in out.stdout, out.stdout
    assert "what would meet it" in out.stdout
    # at least one suggestion that meets it, with the number of poses it needs
    assert any("target is met with" in line and ("second board" in line or "closer board" in line)
               for line in out.stdout.splitlines()), out.stdout


def test_bad_planner_input_exits_2():
    out = run_py("capture_sequencer.plan_sweep", "--rig", RIG)
    assert out.returncode == 2 and "give --target" in out.stderr, out.stderr


def test_dry_run_prints_predicted_sigmas_beside_the_plan(tmp_path):
    out = run_py("capture_sequencer.node", "--plan", "planned", "--rig", RIG, "--max-poses", "24",
                 "--dry-run")
    assert out.returncode == 0, out.stderr
    assert "plan planned: 24 poses" in out.stdout
    assert re.search(r"cam0 -> cam1: rotation \([\d., ]+\) arcsec, translation \([\d., ]+\) mm", out.stdout), out.stdout
    assert "cam0 intrinsics: fx" in out.stdout
    paper = run_py("capture_sequencer.node", "--plan", "paper", "--rig", RIG, "--dry-run", "--predict")
    assert paper.returncode == 0 and "predicted 1-sigma" in paper.stdout, paper.stderr
    plain = run_py("capture_sequencer.node", "--plan", "paper", "--rig", RIG, "--dry-run")
    assert "predicted 1-sigma" not in plain.stdout


def test_plan_file_round_trip_through_the_sequencer(tmp_path, rig):
    plan_file = str(tmp_path / "plan.yaml")
    predicted = str(tmp_path / "predicted.yaml")
    out = run_py("capture_sequencer.plan_sweep", "--rig", RIG, "--max-poses", "20", "--output", plan_file,
                 "--predicted", predicted, "--quiet")
    assert out.returncode == 0, out.stderr
    doc = yaml.safe_load(open(plan_file))
    assert len(doc["poses"]) == 20
    pred = yaml.safe_load(open(predicted))
    assert pred["plan"]["num_poses"] == 20 and len(pred["camera_to_camera"]) == 1
    dry = run_py("capture_sequencer.node", "--plan-file", plan_file, "--rig", RIG, "--dry-run")
    assert dry.returncode == 0, dry.stderr
    assert "plan file: 20 poses" in dry.stdout
    lines = [l for l in dry.stdout.splitlines() if l.startswith("  ") and "outer" in l]
    assert len(lines) == 20
    first = doc["poses"][0]
    assert ("%+9.3f°" % first["outer_deg"]) in lines[0]
    assert "cam0 -> cam1: rotation" in dry.stdout
    bad = dict(doc)
    bad["poses"] = [dict(doc["poses"][0], camera="cam9")]
    bad_file = str(tmp_path / "bad.yaml")
    yaml.safe_dump(bad, open(bad_file, "w"))
    dry = run_py("capture_sequencer.node", "--plan-file", bad_file, "--rig", RIG, "--dry-run")
    assert dry.returncode == 2 and "cam9" in dry.stderr


ARCSEC = math.pi / (180.0 * 3600.0)


def _result_folder(d):
    """A minimal result folder (calibration.yaml of a two-camera rig with sigmas)."""
    T1 = np.eye(4)
    T1[:3, 3] = [-0.088, 0, -0.019]
    cam = {"image_width": 1920, "image_height": 1080, "camera_matrix": [1255, 0, 960, 0, 1255, 540, 0, 0, 1],
           "distortion_model": "plumb_bob", "distortion_coefficients": [-0.4, 0.24, 0, 0, -0.05],
           "T_platform_camera": np.eye(4).reshape(16).tolist(),
           "intrinsics": {"fx": {"value": 1255.0, "sigma": 0.5}, "cx": {"value": 960.0, "sigma": 0.2}}}
    cal = {"turntable_frame": "turntable_platform", "cameras": {"cam0": cam, "cam1": dict(cam, T_platform_camera=T1.reshape(16).tolist())},
           "camera_to_camera": [{"from": "cam0", "to": "cam1", "T_from_to": T1.reshape(16).tolist(),
                                 "rotation_sigma_rad": [v * ARCSEC for v in (10, 20, 5)],
                                 "translation_sigma_m": [1e-4, 5e-5, 3e-4]}],
           "rms_px": 0.07, "sigma0_px": 0.06}
    os.makedirs(d, exist_ok=True)
    yaml.safe_dump(cal, open(os.path.join(d, "calibration.yaml"), "w"))
    return d


def test_report_section_predicted_against_obtained(tmp_path):
    from calibration_report import predicted as P
    from turntable_calibration_files import ResultFolder
    d = _result_folder(str(tmp_path / "result"))
    doc = {"plan": {"kind": "planned", "num_poses": 40}, "corner_sigma_px": 0.05,
           "cameras": {"cam0": {"intrinsics_sigma": {"fx": 0.25, "cx": 0.1}}},
           "camera_to_camera": [{"from": "cam0", "to": "cam1", "rotation_sigma_arcsec": [5, 10, 2.5],
                                 "translation_sigma_mm": [0.05, 0.025, 0.15]}]}
    path = os.path.join(d, "predicted.yaml")
    yaml.safe_dump(doc, open(path, "w"))
    assert P.find_predicted(d) == path
    html = P.section(ResultFolder(d), P.load_predicted(path), path)
    assert "Predicted before the sweep against obtained" in html
    # obtained / predicted = 2 everywhere in this folder
    assert html.count("<td>2.00</td>") == 6 + 2, html
    assert "<td>10.00</td>" in html and "<td>0.1500</td>" in html

