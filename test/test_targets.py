"""The targets people own (issue 15), end to end: a ChArUco board through the main job's live nodes and
through calibrate_bag, a Kalibr AprilGrid target YAML taken as is through calibrate_bag, the report of
partial views with ids.

    source scripts/env.sh; /usr/bin/python3 -m pytest -p no:cacheprovider -v test/test_targets.py

Short sweeps (a few poses per camera); every result is compared with the sim world's truth.
"""
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml
from calibration_validation import sim_truth

import harness

ROOT = harness.ROOT
PY = "/usr/bin/python3"
CHARUCO_WORLD = os.path.join(ROOT, "config", "sim_world_charuco.yaml")
APRILGRID_WORLD = os.path.join(ROOT, "config", "sim_world_aprilgrid.yaml")
KALIBR_TARGET = os.path.join(ROOT, "config", "kalibr_aprilgrid_6x6.yaml")


offline_env = harness.offline_env


def run(cmd, timeout=180):
    return harness.run_offline(cmd, timeout, merge=True)


def within_3_sigma(calib_path, world):
    """The camera-to-camera errors against the truth (sim_truth.report) and the worst |error| / sigma."""
    text, rel = sim_truth.report(str(calib_path), world)
    assert rel, text
    worst = max(float(np.max(np.abs(np.concatenate([dR / rs, dt / ts])))) for _, _, _, dR, dt, rs, ts in rel)
    return text, rel, worst


def lens_errors(calib_path, world):
    """Per camera: (RMS over the frame, max at the image corners) of the lens model against the truth."""
    cal = yaml.safe_load(open(calib_path))
    truth, _ = sim_truth.truth_from_world(world)
    out = {}
    for name, c in cal["cameras"].items():
        e = sim_truth.model_error_px(c, truth["cameras"][name])
        out[name] = (float(np.sqrt(np.mean(np.square(e["frame"])))), max(e["corners"]))
    return out


def near_observations(obs_path, placement):
    doc = yaml.safe_load(open(obs_path))
    names = [p["name"] for p in doc["placements"]]
    assert placement in names, names
    return doc, [o for o in doc["observations"] if o.get("placement") == placement]


# ------------------------------------------------------------------ ChArUco: live nodes, then the bag

@pytest.fixture(scope="module")
def charuco_live(tmp_path_factory):
    """scripts/sim_rig.py --board charuco on a short plan: 3x3 of the paper's poses per camera on the
    checkerboard, then 1 pose per camera on the near A0 ChArUco (the sequencer pauses, the sim
    operator puts the board up)."""
    harness.require_built("rig_sim", "rig_camera", "turntable_calibration", "capture_sequencer", "calibration_report")
    d = tmp_path_factory.mktemp("charuco_live")
    plan = d / "small.yaml"
    harness.small_plan_file(str(plan))
    out = d / "run"
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin:" + env.get("PATH", "")
    p = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim_rig.py"), "--board", "charuco",
                        "--plan-file", str(plan), "--near-grid", "1x1", "--output", str(out)], env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=400)
    return p.returncode, p.stdout.decode("utf-8", "replace"), out


def test_main_job_with_a_charuco_board_detects_partial_views_and_calibrates(charuco_live):
    code, text, out = charuco_live
    assert code == 0, text[-5000:]
    res = out / "results"
    # The printout: the lens model over the frame and at the corners, cam0 -> cam1 against the truth.
    assert re.search(r"cam0  over the frame \(16-px grid\): RMS [0-9.]+ px, max [0-9.]+ px; k3 free", text), text[-3000:]
    assert "cam0 -> cam1" in text and "sweep (turntable) time:" in text
    assert "near_charuco" in open(out / "solver.yaml").read()
    # The near board's views: partial (the A0 board overfills the view), corners with ids.
    doc, near = near_observations(res / "observations.yaml", "near_charuco")
    assert len(near) == 2, [o["image"] for o in near]  # 1 pose per camera
    board = doc["placements"][[p["name"] for p in doc["placements"]].index("near_charuco")]
    assert board.get("type") == "charuco", board
    full = 22 * 15
    for o in near:
        assert 100 < len(o["ids"]) < full, (o["image"], len(o["ids"]))  # in part, most of the frame
    cal = yaml.safe_load(open(res / "calibration.yaml"))
    assert cal["num_observations"] == 18 + 2, cal["num_observations"]
    for name, (rms, corner) in lens_errors(res / "calibration.yaml", CHARUCO_WORLD).items():
        # With the near board the lens model is right over the whole frame (issue 15's Done-when:
        # <= 0.1 px RMS, <= 0.5 px at the image corners; paper grid alone: over 100 px at the corners).
        assert rms < 0.1 and corner < 0.5, (name, rms, corner)
        assert not cal["cameras"][name]["intrinsics"]["k3"].get("fixed"), name
    summary, _, worst = within_3_sigma(res / "calibration.yaml", CHARUCO_WORLD)
    assert worst < 3.0, summary
    # The report draws the partial views (coverage map, residuals) without complaint.
    assert (res / "report" / "index.html").is_file(), text[-3000:]
    html = open(res / "report" / "index.html").read()
    assert "ChArUco, 23 x 16 squares of 50.0 mm, DICT_5X5_1000 markers of 37.5 mm" in html  # the boards table
    for f in ("cam0_coverage.png", "cam1_residual_vectors.png", "cam0_errors.png"):
        assert (res / "report" / f).is_file(), f


def test_calibrate_bag_takes_the_charuco_sweeps_bag(charuco_live):
    """The live run's bag, through calibrate_bag with the same solver config: the same images used and
    the same result (both callers of the one session)."""
    code, text, out = charuco_live
    assert code == 0, text[-3000:]
    again = out / "again"
    rc, so = run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", out / "sweep.bag",
                  "--config", out / "solver.yaml", "--output", again, "--no-report"])
    assert rc == 0, so[-3000:]
    live = yaml.safe_load(open(out / "results" / "calibration.yaml"))
    offline = yaml.safe_load(open(again / "calibration.yaml"))
    assert offline["num_observations"] == live["num_observations"]
    _, near = near_observations(again / "observations.yaml", "near_charuco")
    assert len(near) == 2
    summary, _, worst = within_3_sigma(again / "calibration.yaml", CHARUCO_WORLD)
    assert worst < 3.0, summary


# ------------------------------------------------------------------ AprilGrid: a Kalibr target YAML as is

@pytest.fixture(scope="module")
def april_bag(tmp_path_factory):
    """The sim rig rendered with the AprilGrid of config/kalibr_aprilgrid_6x6.yaml, half the paper's poses."""
    harness.require_built("rig_sim", "turntable_calibration")
    d = tmp_path_factory.mktemp("april")
    bag = d / "april.bag"
    rc, so = run([PY, os.path.join(ROOT, "scripts", "make_sim_bag.py"), "--plan", "paper", "--every", "2",
                  "--world", APRILGRID_WORLD, "--output", bag, "--truth", d / "truth.yaml", "--quiet"])
    assert rc == 0, so[-3000:]
    return bag


def solver_with_board(folder, board):
    with open(os.path.join(ROOT, "config", "solver.yaml")) as f:
        solver = yaml.safe_load(f)
    solver["board"] = board
    with open(folder / "solver.yaml", "w") as f:
        yaml.safe_dump(solver, f)
    return folder / "solver.yaml"


def test_kalibr_aprilgrid_target_yaml_as_is_calibrates_the_rendered_rig(april_bag, tmp_path):
    """calibrate_bag with `board: {kalibr_target: FILE}` pointing at the Kalibr target YAML the sim
    rendered, copied unchanged: every image used, Kalibr's corner ids, cam0 -> cam1 within its 3 sigma."""
    shutil.copy(KALIBR_TARGET, tmp_path / "my_kalibr_target.yaml")
    config = solver_with_board(tmp_path, {"kalibr_target": "my_kalibr_target.yaml"})  # relative to the config
    out = tmp_path / "out"
    rc, so = run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", april_bag, "--config", config,
                  "--output", out, "--no-report"])
    assert rc == 0, so[-3000:]
    cal = yaml.safe_load(open(out / "calibration.yaml"))
    assert cal["num_observations"] == 16, cal["num_observations"]
    doc = yaml.safe_load(open(out / "observations.yaml"))
    assert doc["placements"][0].get("type") == "aprilgrid", doc["placements"][0]
    # Kalibr's corner ids: 12 x 12 corners of 6 x 6 tags, every view seen with ids from that range.
    for o in doc["observations"]:
        assert len(o["ids"]) >= 8 and max(o["ids"]) < 144 and min(o["ids"]) >= 0
    summary, _, worst = within_3_sigma(out / "calibration.yaml", APRILGRID_WORLD)
    print(summary)
    assert worst < 3.0, summary


def test_a_kalibr_target_of_the_wrong_size_uses_nothing_wrongly(april_bag, tmp_path):
    """The same bag with a Kalibr target YAML one tag column short (5 x 6 instead of 6 x 6): no view
    is used with wrong ids; the images are refused with a reason that names the board."""
    with open(KALIBR_TARGET) as f:
        text = f.read()
    (tmp_path / "wrong.yaml").write_text(re.sub(r"tagCols: 6", "tagCols: 5", text))
    config = solver_with_board(tmp_path, {"kalibr_target": "wrong.yaml"})
    out = tmp_path / "out"
    rc, so = run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", april_bag, "--config", config,
                  "--output", out, "--no-report"])
    assert rc != 0, so[-3000:]
    assert not (out / "calibration.yaml").exists()
    assert "aprilgrid 5x6 tag36h11" in so, so[-3000:]
