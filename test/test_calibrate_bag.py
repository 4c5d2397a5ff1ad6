"""calibrate_bag on simulated bags (issue 5). No roscore: the bags come from make_sim_bag.

    source /path/to/install/setup.bash
    /usr/bin/python3 -m pytest -p no:cacheprovider test/test_calibrate_bag.py

Each bag is rendered by rig_sim at the TRUE turntable pose (scripts/make_sim_bag.py plans it with
sweep_planner.planning, `rosrun rig_sim make_sim_bag` renders it); the results are compared
with the sim world's truth. Configs that must succeed on the paper's 4x4 sweep hold k3 fixed: the
sweep leaves k3 so loose that the core may (rightly) refuse a distortion that folds back.
"""
import os
import re
import sys

import numpy as np
import pytest
import turntable_calibration_files
import yaml
from calibration_validation import sim_truth

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

PY = "/usr/bin/python3"
MAKE_BAG = os.path.join(ROOT, "scripts", "make_sim_bag.py")
TIMEOUT = 120


def run(cmd, timeout=TIMEOUT):
    return harness.run_offline(cmd, timeout)


def calibrate(args, timeout=TIMEOUT, report=False):
    """calibrate_bag ARGS; without the report (--no-report) unless asked: the report has its tests."""
    return run(["rosrun", "turntable_calibration", "calibrate_bag"] + [str(a) for a in args]
               + ([] if report else ["--no-report"]), timeout)


def add_prediction(bag, out_dir):
    """What the sequencer's --predict adds to its bag: the paper plan's predicted.yaml (sweep_planner
    on the nominal rig) on /sequencer/predicted. Returns the text."""
    import rosbag
    import rospy
    from std_msgs.msg import String
    from sweep_planner import accuracy
    from sweep_planner.planning import make_plan
    from sweep_planner.rig import load_rig
    rig = load_rig(os.path.join(ROOT, "config", "rig_nominal.yaml"))
    plan = make_plan(rig, "paper", None)
    path = accuracy.write_predicted(str(out_dir / "paper.predicted.yaml"), rig, plan,
                                    accuracy.predict_plan(rig, plan, 0.05), 0.05)
    text = open(path).read()
    with rosbag.Bag(str(bag), "a") as b:
        b.write("/sequencer/predicted", String(data=text), rospy.Time.from_sec(b.get_start_time()))
    return text


def make_bag(out, *args, plan="paper"):
    rc, so, se = run([PY, MAKE_BAG, "--plan", plan, "--output", str(out), "--quiet"] + [str(a) for a in args])
    assert rc == 0, "make_sim_bag failed (%d):\n%s\n%s" % (rc, so, se)
    return out


def write_config(path, cameras=("cam0", "cam1"), fixed=("k3",), board=(9, 6), extra="", cam_extra=""):
    lines = ["board:", "  inner_corners: [%d, %d]" % board, "  square_size: 0.05",
             "turntable:", "  joint_states_topic: /turntable/joint_states",
             "  outer_joint: turntable_outer", "  inner_joint: turntable_inner", "cameras:"]
    for c in cameras:
        lines += ["  - name: %s" % c, "    image_topic: /%s/image_raw" % c]
        if fixed:
            lines.append("    fixed: [%s]" % ", ".join(fixed))
        if cam_extra:
            lines.append(cam_extra)
    open(path, "w").write("\n".join(lines) + "\n" + extra)
    return path


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """The paper's sweep (32 images, mono8, sequencer layout) and the truth."""
    rc, _, _ = run(["rospack", "find", "rig_sim"])
    assert rc == 0, "rig_sim (make_sim_bag) is not in the sourced workspace: build it and source install/setup.bash"
    d = tmp_path_factory.mktemp("calibrate_bag")
    make_bag(d / "paper.bag", "--truth", d / "truth.yaml", "--seed", 11)
    return {"dir": d, "bag": d / "paper.bag", "truth": sim_truth.load_truth(str(d / "truth.yaml")),
            "truth_path": d / "truth.yaml", "config": write_config(d / "config.yaml"),
            "predicted": add_prediction(d / "paper.bag", d)}


@pytest.fixture(scope="module")
def paper_result(sim):
    out = sim["dir"] / "out_paper"
    rc, so, se = calibrate(["--bag", sim["bag"], "--config", sim["config"], "--output", out], report=True)
    return {"rc": rc, "stdout": so, "stderr": se, "out": out}


def check_schema(path):
    with open(path) as f:
        c = yaml.safe_load(f)
    assert set(c["cameras"]) == {"cam0", "cam1"}
    for name, cam in c["cameras"].items():
        for k in ("image_width", "image_height", "camera_matrix", "distortion_model",
                  "distortion_coefficients", "T_platform_camera"):
            assert k in cam, "%s: %s missing in %s" % (name, k, path)
        assert (cam["image_width"], cam["image_height"]) == (1920, 1080)
        K = np.array(cam["camera_matrix"], dtype=float)
        assert K.shape == (9,) and K[1] == 0 and K[3] == 0 and list(K[6:]) == [0, 0, 1]
        assert cam["distortion_model"] == "plumb_bob"
        assert len(cam["distortion_coefficients"]) == 5
        T = np.array(cam["T_platform_camera"], dtype=float)
        assert T.shape == (16,)
        T = T.reshape(4, 4)
        np.testing.assert_allclose(T[3], [0, 0, 0, 1])
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    return c


def test_paper_sweep_calibrates_within_its_sigmas(sim, paper_result):
    r = paper_result
    assert r["rc"] == 0, r["stderr"][-3000:]
    assert "detecting [" in r["stderr"] and "left" in r["stderr"]  # progress bar with the time left
    assert "=== Calibration summary ===" in r["stdout"]
    for f in ("calibration.yaml", "cam0.yaml", "cam1.yaml", "camchain.yaml", "observations.yaml", "residuals.yaml"):
        assert (r["out"] / f).is_file(), f
    check_schema(r["out"] / "calibration.yaml")
    calib = sim_truth.load_calibration(str(r["out"] / "calibration.yaml"))
    err = sim_truth.compare(calib, sim["truth"])
    print(sim_truth.format_errors(err))
    for name, e in err["cameras"].items():
        s = e["sigma"]
        assert calib["cameras"][name]["num_images"] == 16
        for k in ("fx", "fy", "cx", "cy"):
            assert abs(e[k]) < 4 * s[k] + 0.05, "%s.%s: error %.3f px, sigma %.3f" % (name, k, e[k], s[k])
        assert e["trans_mm"] < 5.0 and e["rot_arcsec"] < 300
    (pair,) = err["pairs"]
    assert np.all(pair["rot_z"] < 4), pair
    assert np.all(pair["trans_z"] < 4), pair
    assert pair["trans_mm"] < 3.0 and pair["rot_arcsec"] < 120  # the paper: < 1 mm with more data


def test_the_report_comes_with_the_prediction_and_the_verdict(sim, paper_result):
    """A first-time user's offline run (issue 20): the report folder, the predicted-against-obtained
    section from the bag's /sequencer/predicted (nothing copied by hand), and the verdict last."""
    r = paper_result
    assert r["rc"] == 0, r["stderr"][-3000:]
    assert (r["out"] / "predicted.yaml").read_text() == sim["predicted"]
    index = r["out"] / "report" / "index.html"
    html = index.read_text()
    assert "Predicted before the sweep against obtained" in html and "Verdict:" in html
    assert re.search(r"report \[#+\s*\] \d+/\d+ .* about \d+ s left", r["stderr"])  # its progress lines
    assert r["stdout"].strip().splitlines()[-1] == str(index)
    last = r["stderr"].strip().splitlines()[-1]
    assert last.startswith("VERDICT: NOT TRUSTED near the image edges") and last.endswith("; report: %s" % index), last


def test_observations_resolve_gives_the_same_result(sim, paper_result):
    assert paper_result["rc"] == 0
    out2 = sim["dir"] / "out_resolve"
    rc, so, se = calibrate(["--observations", paper_result["out"] / "observations.yaml",
                            "--config", sim["config"], "--output", out2])
    assert rc == 0, se
    # --no-report: no report, the verdict still last (without a report to point at); the prediction
    # beside the observations comes along.
    assert not (out2 / "report").exists()
    assert so.strip().splitlines()[-1].startswith("VERDICT: NOT TRUSTED near the image edges"), so[-2000:]
    assert (out2 / "predicted.yaml").read_text() == sim["predicted"]
    a = sim_truth.load_calibration(str(paper_result["out"] / "calibration.yaml"))
    b = sim_truth.load_calibration(str(out2 / "calibration.yaml"))
    for n in ("cam0", "cam1"):
        ca, cb = a["cameras"][n], b["cameras"][n]
        for k in ("fx", "fy", "cx", "cy"):
            assert abs(ca[k] - cb[k]) < 1e-3 * ca["sigma"][k], (n, k, ca[k], cb[k])
        np.testing.assert_allclose(ca["T"], cb["T"], atol=1e-7)
        np.testing.assert_allclose(ca["dist"], cb["dist"], atol=1e-6)


def test_moving_pairing_of_a_stop_and_go_bag_gives_the_same_result(sim, paper_result):
    """pairing.mode moving (issue 32: every image's angles interpolated at its exposure's midpoint)
    on the stop-and-go bag: the standstill images interpolate to their windows' means within the
    sigmas, with a velocity of ~0, and the calibration is the standstill mode's within its sigmas."""
    assert paper_result["rc"] == 0
    out = sim["dir"] / "out_moving"
    cfg = write_config(sim["dir"] / "config_moving.yaml", extra="pairing: {mode: moving}\n")
    rc, so, se = calibrate(["--bag", sim["bag"], "--config", cfg, "--output", out])
    assert rc == 0, se[-3000:]
    still = turntable_calibration_files.load_observations(str(paper_result["out"] / "observations.yaml"))
    moving = turntable_calibration_files.load_observations(str(out / "observations.yaml"))
    assert [o["image"] for o in moving["observations"]] == [o["image"] for o in still["observations"]]
    worst_angle = worst_rate = 0.0
    for a, b in zip(still["observations"], moving["observations"]):
        assert a["outer_rate"] == a["inner_rate"] == 0.0  # the standstill mode writes no rates
        assert "angle_rates" in next(r for r in moving["raw_observations"] if r["image"] == b["image"])
        for k in ("outer", "inner"):
            s = np.hypot(a[k + "_sigma"], b[k + "_sigma"])
            assert s > 0
            worst_angle = max(worst_angle, abs(a[k] - b[k]) / s)
            worst_rate = max(worst_rate, abs(b[k + "_rate"]))
    print("moving pairing of standstill images: largest angle difference %.2f sigma, largest |velocity| %.2e rad/s"
          % (worst_angle, worst_rate))
    assert worst_angle < 3.0
    assert worst_rate < 1e-3  # rad/s (the moves run at up to 0.17 rad/s)
    # The two results differ by what the two pairings' angle errors do (here the angles make 70-85 %
    # of the camera-to-camera variance, and the two modes' angles differ by about their sigma): of
    # the order of one sigma, never beyond three; and the moving mode's sigmas are the same size.
    a = sim_truth.load_calibration(str(paper_result["out"] / "calibration.yaml"))
    b = sim_truth.load_calibration(str(out / "calibration.yaml"))
    worst, ratios = 0.0, []
    for n in ("cam0", "cam1"):
        ca, cb = a["cameras"][n], b["cameras"][n]
        for k in ("fx", "fy", "cx", "cy"):
            worst = max(worst, abs(ca[k] - cb[k]) / ca["sigma"][k])
        ratios += [cb["sigma"][k] / ca["sigma"][k] for k in ca["sigma"]]
    (pa,), (pb,) = a["pairs"], b["pairs"]
    dt = pb["T"][:3, 3] - pa["T"][:3, 3]
    dr = sim_truth.rotation_vector(pa["T"][:3, :3].T @ pb["T"][:3, :3])
    pair = max(np.max(np.abs(dt) / pa["trans_sigma"]), np.max(np.abs(dr) / pa["rot_sigma"]))
    ratios += list(pb["trans_sigma"] / pa["trans_sigma"]) + list(pb["rot_sigma"] / pa["rot_sigma"])
    print("moving against standstill pairing: largest intrinsic difference %.2f sigma, camera-to-camera %.2f sigma; "
          "the moving mode's sigmas %.2f .. %.2f x the standstill mode's" % (worst, pair, min(ratios), max(ratios)))
    assert worst < 3.0 and pair < 3.0
    assert 0.8 < min(ratios) and max(ratios) < 1.25


def _observations(path):
    o = turntable_calibration_files.load_observations(str(path))
    return [(x["camera"], x["stamp"], x["outer"], x["inner"], list(x["ids"]), list(x["corners"]))
            for x in o["raw_observations"]]


def test_bz2_bag_gives_the_uncompressed_bags_observations(sim, paper_result, tmp_path):
    """`rosbag record --bz2`: the same sweep (same seed) with bz2 chunks, decompressed over two
    threads into temporary copies, gives exactly the uncompressed bag's observations; a chunk
    that cannot be decompressed is left out (named, with its times) and the rest is used."""
    assert paper_result["rc"] == 0
    bag = make_bag(tmp_path / "paper_bz2.bag", "--seed", 11, "--compression", "bz2")
    assert re.search(r"compression:\s+bz2 \[33/33 chunks", run(["rosbag", "info", str(bag)])[1])
    out = tmp_path / "out"
    rc, so, se = calibrate(["--bag", bag, "--config", sim["config"], "--output", out, "--threads", 2])
    assert rc == 0, se[-3000:]
    assert re.search(r"33 bz2-compressed chunks \(\d+ MB uncompressed\): \d+ messages decompressed over 2 threads", se), se
    assert _observations(out / "observations.yaml") == _observations(paper_result["out"] / "observations.yaml")
    # One chunk's bz2 stream damaged in the middle of the file (an image of cam1 in it).
    import rosbag as rb
    with rb.Bag(str(bag)) as b:
        chunk = b._chunks[len(b._chunks) * 3 // 4]
    data = bytearray(bag.read_bytes())
    middle = chunk.pos + 200000
    data[middle:middle + 64] = bytes(64)
    damaged = tmp_path / "damaged.bag"
    damaged.write_bytes(bytes(data))
    out2 = tmp_path / "out_damaged"
    rc, so, se = calibrate(["--bag", damaged, "--config", sim["config"], "--output", out2, "--threads", 2])
    assert "chunks that cannot be decompressed were left out, the rest is used; lost" in se, se[-3000:]
    assert re.search(r"lost; %.3f to %.3f s" % (chunk.start_time.to_sec(), chunk.end_time.to_sec()), se), se[-3000:]
    assert rc == 0, se[-3000:]
    assert len(_observations(out2 / "observations.yaml")) == 31


@pytest.mark.parametrize("encoding", ["mono16", "bgr8", "rgb8", "bayer_rggb8", "compressed"])
def test_each_image_encoding(sim, encoding, tmp_path):
    bag = make_bag(tmp_path / ("%s.bag" % encoding), "--encoding", encoding, "--every", 2, "--seed", 3)
    out = tmp_path / "out"
    rc, so, se = calibrate(["--bag", bag, "--config", sim["config"], "--output", out])
    assert rc == 0, se[-3000:]
    if encoding == "compressed":
        assert "using /cam0/image_raw/compressed" in se
    obs = turntable_calibration_files.load_observations(str(out / "observations.yaml"))
    assert len(obs["observations"]) == 16 and not obs["rejected"]
    assert all(c["initial_source"] == "camera_info" for c in obs["cameras"])
    err = sim_truth.compare(sim_truth.load_calibration(str(out / "calibration.yaml")), sim["truth"])
    for name, e in err["cameras"].items():
        assert abs(e["fx"]) < 6 and abs(e["cx"]) < 3 and abs(e["cy"]) < 3, (encoding, name, e)
    assert err["pairs"][0]["trans_mm"] < 4, err["pairs"]


@pytest.fixture(scope="module")
def plain_bag(sim):
    """`rosbag record` of the topics: no capture log, no plan, camera_info with K = 0."""
    return make_bag(sim["dir"] / "plain.bag", "--no-capture-log", "--camera-info", "zeros", "--every", 2, "--seed", 4)


def test_plain_rosbag_record_without_capture_log(sim, plain_bag):
    info = run(["rosbag", "info", "--yaml", str(plain_bag)])[1]
    assert "/sequencer/capture_log" not in info and "/cam0/image_raw" in info
    # No plausible K in camera_info: the data sheet keys, then the default field of view.
    cfg = write_config(sim["dir"] / "sheet.yaml", cam_extra="    focal_length_mm: 3.6\n    pixel_size_um: 3.0")
    for config, source in ((cfg, "data sheet"), (sim["config"], "default field of view")):
        out = sim["dir"] / ("out_plain_" + source.replace(" ", "_"))
        rc, so, se = calibrate(["--bag", plain_bag, "--config", config, "--output", out])
        assert rc == 0, se[-3000:]
        assert "cam0: initial intrinsics from " in se and source in se, se
        err = sim_truth.compare(sim_truth.load_calibration(str(out / "calibration.yaml")), sim["truth"])
        assert all(abs(e["fx"]) < 6 for e in err["cameras"].values()), err


def test_coverage_plan_calibrates_the_full_model(sim, tmp_path):
    """k3 free: a sweep that reaches the image corners constrains it (the coverage plan, every 8th pose: 40 images)."""
    bag = make_bag(tmp_path / "coverage.bag", "--every", 8, "--seed", 5, plan="coverage")
    out = tmp_path / "out"
    rc, so, se = calibrate(["--bag", bag, "--config", write_config(tmp_path / "c.yaml", fixed=()),
                            "--output", out], timeout=150)
    assert rc == 0, se[-3000:]
    calib = sim_truth.load_calibration(str(out / "calibration.yaml"))
    err = sim_truth.compare(calib, sim["truth"])
    print(sim_truth.format_errors(err))
    for name, e in err["cameras"].items():
        for k in ("fx", "fy", "cx", "cy"):
            assert abs(e[k]) < 4 * e["sigma"][k] + 0.05, (name, k, e[k], e["sigma"][k])
        assert abs(calib["cameras"][name]["dist"][4] - sim["truth"]["cameras"][name]["dist"][4]) < 0.03
    assert np.all(err["pairs"][0]["rot_z"] < 4) and np.all(err["pairs"][0]["trans_z"] < 4), err["pairs"]
    assert err["pairs"][0]["trans_mm"] < 1.0  # the paper's claim, with coverage


# ------------------------------------------------------------------------------- bad input
def test_truncated_and_unindexed_bags_use_what_is_readable(sim, tmp_path):
    data = open(sim["bag"], "rb").read()
    cut = data[: int(len(data) * 0.7)]
    (tmp_path / "truncated.bag").write_bytes(cut)
    # What a killed recorder leaves: the header's index position still 0, no index at the end.
    unindexed = bytearray(cut)
    i = unindexed.find(b"index_pos=", 0, 4096)
    unindexed[i + 10:i + 18] = b"\0" * 8
    (tmp_path / "unindexed.bag").write_bytes(bytes(unindexed))
    for name, what in (("truncated.bag", "truncated"), ("unindexed.bag", "not indexed")):
        out = tmp_path / ("out_" + name)
        rc, so, se = calibrate(["--bag", tmp_path / name, "--config", sim["config"], "--output", out])
        assert what in se and "using what is readable" in se and "messages readable after reindexing" in se, se
        assert rc == 0, se[-3000:]
        obs = turntable_calibration_files.load_observations(str(out / "observations.yaml"))
        assert 16 < len(obs["observations"]) < 32  # all of cam0, part of cam1
    assert not any(n.startswith("calibrate_bag_") for n in os.listdir("/tmp")
                   if os.path.getmtime(os.path.join("/tmp", n)) > os.path.getmtime(tmp_path / "unindexed.bag"))


def test_empty_bags(sim, tmp_path):
    (tmp_path / "zero.bag").write_bytes(b"")
    rc, so, se = calibrate(["--bag", tmp_path / "zero.bag", "--config", sim["config"], "--output", tmp_path / "o1"])
    assert rc == 3 and "empty (0 bytes)" in se, se
    rc, _, se_ = run([PY, "-c", "import rosbag, sys; rosbag.Bag(sys.argv[1], 'w').close()", str(tmp_path / "e.bag")])
    assert rc == 0, se_
    rc, so, se = calibrate(["--bag", tmp_path / "e.bag", "--config", sim["config"], "--output", tmp_path / "o2"])
    assert rc == 1 and "the bag is empty" in se and "/turntable/joint_states" in se, se
    (tmp_path / "text.bag").write_text("hello\n")
    rc, so, se = calibrate(["--bag", tmp_path / "text.bag", "--config", sim["config"], "--output", tmp_path / "o3"])
    assert rc == 3 and "not a ROS bag" in se, se


def test_missing_topics_are_listed_with_what_the_bag_holds(sim, tmp_path):
    cfg = write_config(tmp_path / "c.yaml", cameras=("cam0", "cam1", "cam7"))
    rc, so, se = calibrate(["--bag", sim["bag"], "--config", cfg, "--output", tmp_path / "o"])
    assert rc == 1
    assert "/cam7/image_raw (images of cam7)" in se, se
    assert "/cam0/image_raw (sensor_msgs/Image, 16 messages)" in se, se
    assert "/turntable/joint_states (sensor_msgs/JointState" in se, se
    assert "/cam1/image_raw (images" not in se


@pytest.fixture(scope="module")
def mixed(sim):
    """The paper sweep plus 3 cam0 images with the board out of view and 2 taken while moving."""
    d = sim["dir"]
    poses = open(str(sim["bag"]) + ".poses.txt").read().splitlines()
    poses = [p for p in poses if p.strip() and not p.startswith("#")]

    def moving_after(line):  # half-way through a 0.1 rad move of the outer axis: the board is in view
        cam, outer, inner, seg = line.split()[:4]
        return "%s %.9f %s %s moving" % (cam, float(outer) + 0.1, inner, seg)

    noboard = ["cam0 1.0 0.0 board0", "cam0 1.1 0.1 board0", "cam0 -1.2 0.0 board0"]
    assert poses[5].startswith("cam0") and poses[25].startswith("cam1")
    lines = (poses[:5] + noboard + poses[5:6] + [moving_after(poses[5])] + poses[6:26] +
             [moving_after(poses[25])] + poses[26:])
    path = d / "mixed.poses.txt"
    path.write_text("\n".join(lines) + "\n")
    bag = d / "mixed.bag"
    rc, so, se = run(["rosrun", "rig_sim", "make_sim_bag", "--world", os.path.join(ROOT, "config", "sim_world.yaml"),
                      "--poses", str(path), "--output", str(bag), "--seed", 11, "--quiet"])
    assert rc == 0, se
    out = d / "out_mixed"
    rc, so, se = calibrate(["--bag", bag, "--config", sim["config"], "--output", out])
    return {"rc": rc, "stdout": so, "stderr": se, "out": out}


def test_images_without_board_are_counted_and_listed(mixed):
    assert mixed["rc"] == 0, mixed["stderr"][-3000:]
    obs = turntable_calibration_files.load_observations(str(mixed["out"] / "observations.yaml"))
    noboard = [r for r in obs["rejected"] if "moved" not in r["reason"]]
    assert len(noboard) == 3 and all(r["camera"] == "cam0" for r in noboard), obs["rejected"]
    cam0 = [c for c in obs["cameras"] if c["name"] == "cam0"][0]
    assert cam0["stats"]["no_board"] == 3 and cam0["stats"]["used"] == 16
    assert "images not used:" in mixed["stderr"]
    assert "3 image(s) of cam0" in mixed["stderr"]
    for r in noboard:  # listed by stamp
        assert "%.3f" % r["stamp"] in mixed["stderr"]


def test_images_taken_while_moving_are_rejected(mixed):
    obs = turntable_calibration_files.load_observations(str(mixed["out"] / "observations.yaml"))
    moving = [r for r in obs["rejected"] if "moved" in r["reason"]]
    assert sorted(r["camera"] for r in moving) == ["cam0", "cam1"], obs["rejected"]
    assert all(c["stats"]["rejected_moving"] == 1 for c in obs["cameras"])
    assert "the turntable moved during the exposure window (evidence: angles)" in mixed["stderr"]
    # the summary table's "moving" column
    row = [l for l in mixed["stdout"].splitlines() if l.startswith("cam1 ")][0].split()
    assert row[1:7] == ["17", "17", "0", "1", "0", "16"], row


@pytest.fixture(scope="module")
def few(sim):
    """4 poses of cam0 and only 2 of cam1."""
    d = sim["dir"]
    poses = open(str(sim["bag"]) + ".poses.txt").read().splitlines()
    lines = [p for p in poses if p.startswith("cam0")][::4] + [p for p in poses if p.startswith("cam1")][:2]
    (d / "few.poses.txt").write_text("\n".join(lines) + "\n")
    bag = d / "few.bag"
    rc, so, se = run(["rosrun", "rig_sim", "make_sim_bag", "--world", os.path.join(ROOT, "config", "sim_world.yaml"),
                      "--poses", str(d / "few.poses.txt"), "--output", str(bag), "--seed", 12, "--quiet"])
    assert rc == 0, se
    return bag


def test_camera_with_too_few_images_is_named(sim, few, tmp_path):
    rc, so, se = calibrate(["--bag", few, "--config", sim["config"], "--output", tmp_path / "o"])
    assert rc == 1
    assert "camera 'cam1' has 2 usable image(s)" in se and "at least 3" in se, se
    assert (tmp_path / "o" / "observations.yaml").is_file()  # nothing detected is lost
    assert not (tmp_path / "o" / "calibration.yaml").exists()


def test_wrong_board_size_in_config(sim, few, tmp_path):
    rc, so, se = calibrate(["--bag", few, "--config", write_config(tmp_path / "c.yaml", board=(7, 6)),
                            "--output", tmp_path / "o"])
    assert rc == 1
    assert "no image with a detected board" in se, se
    obs = turntable_calibration_files.load_observations(str(tmp_path / "o" / "observations.yaml"))
    assert not obs["observations"]
    rej = obs["rejected"]
    assert sorted(r["camera"] for r in rej) == ["cam0"] * 4 + ["cam1"] * 2, rej
    for r in rej:  # each counted with its reason and listed by stamp
        assert "larger than configured" in r["reason"] or "no 7x6 checkerboard found" in r["reason"], r
        assert "%.3f" % r["stamp"] in se
    assert re.search(r"\d image\(s\) of cam0: .*(larger than configured|no 7x6 checkerboard)", se), se


@pytest.mark.parametrize("mutation, key", [
    (lambda t: t.replace("  square_size: 0.05\n", "  square_size: 0.05\n  colour: red\n"), "board.colour: unknown key"),
    (lambda t: t.replace("  square_size: 0.05\n", ""), "board.square_size: missing"),
    (lambda t: t.replace("    image_topic: /cam1/image_raw\n", ""), "cameras[1].image_topic: missing"),
    (lambda t: t.replace("  outer_joint:", "  outer_jiont:"), "turntable.outer_jiont: unknown key"),
    (lambda t: t + "solver:\n  max_iteration: 3\n", "solver.max_iteration: unknown key"),
])
def test_config_with_unknown_or_missing_key_is_named(sim, tmp_path, mutation, key):
    text = mutation(open(sim["config"]).read())
    (tmp_path / "bad.yaml").write_text(text)
    rc, so, se = calibrate(["--bag", sim["bag"], "--config", tmp_path / "bad.yaml", "--output", tmp_path / "o"], timeout=30)
    assert rc == 2, se
    assert key in se, se
    assert not (tmp_path / "o").exists()


def test_a_result_file_passed_as_the_solver_config_is_refused(sim, paper_result, tmp_path):
    assert paper_result["rc"] == 0, paper_result["stderr"][-3000:]
    result = paper_result["out"] / "calibration.yaml"
    rc, so, se = calibrate(["--bag", sim["bag"], "--config", result, "--output", tmp_path / "o"], timeout=30)
    assert rc == 2, se
    assert "%s: this is a calibration result" % result in se, se
    assert "not a solver configuration" in se and "config/solver.yaml" in se, se
    assert not (tmp_path / "o").exists()
