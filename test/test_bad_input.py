"""Bad input refused with a message naming what and where (issue 8); the cases that
test/test_calibrate_bag.py, test/test_sequencer.py and the driver tests do not already cover.

calibrate_bag on a simulated paper sweep (scripts/make_sim_bag.py) rewritten with rosbag:
dark, blurred and partly out-of-view images, a duplicated image, duplicate / out-of-order / NaN /
infinite joint-state stamps and angles; a camera that never sees the board; a config with a wrong
type. The calibration node with a wrongly typed config (real roscore). The sequencer with soft
limits that the planned grid would leave. No crash, nothing detected lost, non-zero exits where
the command fails.
"""
import math
import os
import re
import subprocess

import numpy as np
import pytest
import turntable_calibration_files
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
import harness  # noqa: E402

PY = "/usr/bin/python3"
TIMEOUT = 150


def run(cmd, timeout=TIMEOUT):
    return harness.run_offline(cmd, timeout, cwd="/")


def calibrate(*args):
    return run(["rosrun", "turntable_calibration", "calibrate_bag"] + list(args))


def write_config(path, square="0.05", corners="[9, 6]"):
    text = ("board:\n  inner_corners: %s\n  square_size: %s\n"
            "turntable:\n  joint_states_topic: /turntable/joint_states\n"
            "  outer_joint: turntable_outer\n  inner_joint: turntable_inner\n"
            "cameras:\n  - name: cam0\n    image_topic: /cam0/image_raw\n    fixed: [k3]\n"
            "  - name: cam1\n    image_topic: /cam1/image_raw\n    fixed: [k3]\n") % (corners, square)
    open(str(path), "w").write(text)
    return str(path)


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    harness.require_built("rig_sim", "turntable_calibration")   # make_sim_bag, calibrate_bag
    d = tmp_path_factory.mktemp("bad_input")
    bag = d / "paper.bag"
    rc, so, se = run([PY, os.path.join(ROOT, "scripts", "make_sim_bag.py"), "--plan", "paper", "--output", bag,
                      "--seed", "31", "--quiet"])
    assert rc == 0, so + se
    return {"dir": d, "bag": str(bag), "config": write_config(d / "config.yaml")}


def rewrite(src, dst, image_fn=None, joint_fn=None, extra=None):
    """Copy bag src to dst; image_fn(camera, k, msg) -> [msgs]; joint_fn(list of (msg, t)) -> list."""
    import rosbag
    counts = {}
    joints = []
    with rosbag.Bag(src) as inp, rosbag.Bag(dst, "w") as out:
        for topic, msg, t in inp.read_messages():
            if topic == "/turntable/joint_states" and joint_fn:
                joints.append((msg, t))
                continue
            m = re.match(r"^/(cam\d+)/image_raw$", topic)
            if m and image_fn:
                cam = m.group(1)
                k = counts.get(cam, 0)
                counts[cam] = k + 1
                for mm in image_fn(cam, k, msg):
                    out.write(topic, mm, t)
                continue
            out.write(topic, msg, t)
        if joint_fn:
            for msg, t in joint_fn(joints):
                out.write("/turntable/joint_states", msg, t)
    return dst


def as_array(msg):
    assert msg.encoding == "mono8", msg.encoding
    return np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.step)[:, :msg.width]


def with_pixels(msg, a):
    import copy
    m = copy.deepcopy(msg)
    m.data = np.ascontiguousarray(a, dtype=np.uint8).tobytes()
    m.step = m.width
    return m


DARK, BLURRED, PARTLY, DUPLICATE, NAN_IMAGE = ("cam0", 2), ("cam0", 5), ("cam0", 9), ("cam1", 3), ("cam1", 7)


@pytest.fixture(scope="module")
def bad(sim):
    import copy
    import cv2
    stamps = {}

    def images(cam, k, msg):
        stamps[(cam, k)] = msg.header.stamp.to_sec()
        a = as_array(msg)
        if (cam, k) == DARK:
            return [with_pixels(msg, (a.astype(np.float64) * 0.03).astype(np.uint8))]
        if (cam, k) == BLURRED:
            return [with_pixels(msg, cv2.GaussianBlur(a, (0, 0), 20.0))]
        if (cam, k) == PARTLY:   # the board's left part leaves the image: a third of the frame gone
            shift = a.shape[1] // 3 + 200
            b = np.roll(a, -shift, axis=1)
            b[:, a.shape[1] - shift:] = int(np.median(a))
            return [with_pixels(msg, b)]
        if (cam, k) == DUPLICATE:
            return [msg, copy.deepcopy(msg)]
        return [msg]

    def joints(js):
        out = []
        for k, (msg, t) in enumerate(js):
            out.append((msg, t))
            if k % 97 == 5:                         # duplicate stamps
                out.append((copy.deepcopy(msg), t))
        # out of order: in a few places two neighbours trade their bag times, so the reader
        # meets their header stamps backwards
        for k in range(50, len(out) - 2, 211):
            (m0, t0), (m1, t1) = out[k], out[k + 1]
            if m0.header.stamp != m1.header.stamp:
                out[k], out[k + 1] = (m0, t1), (m1, t0)
        # NaN / inf angles: every joint state within 0.5 s of one cam1 image
        nan_at = stamps[NAN_IMAGE]
        n_nan = 0
        for k, (msg, t) in enumerate(out):
            if abs(msg.header.stamp.to_sec() - nan_at) < 0.5:
                m = copy.deepcopy(msg)
                m.position = [float("nan") if n_nan % 2 == 0 else m.position[0], float("inf")]
                out[k] = (m, t)
                n_nan += 1
        assert n_nan >= 4
        return out

    dst = str(sim["dir"] / "bad.bag")
    # images first (the joint pass needs their stamps): two rewrites
    tmp = str(sim["dir"] / "bad_images.bag")
    rewrite(sim["bag"], tmp, image_fn=images)
    rewrite(tmp, dst, joint_fn=joints)
    out = sim["dir"] / "out_bad"
    rc, so, se = calibrate("--bag", dst, "--config", sim["config"], "--output", out)
    return {"rc": rc, "stdout": so, "stderr": se, "out": out, "stamps": stamps}


def _rejected(bad):
    obs = turntable_calibration_files.load_observations(str(bad["out"] / "observations.yaml"))
    return obs, {(r["camera"], round(r["stamp"], 3)): r["reason"] for r in obs["rejected"]}


def _reason(bad, which):
    obs, rej = _rejected(bad)
    key = (which[0], round(bad["stamps"][which], 3))
    assert key in rej, "image %s at %.3f not listed as rejected: %s" % (which, key[1], obs["rejected"])
    assert "%.3f" % bad["stamps"][which] in bad["stderr"], "stamp not named on the console:\n" + bad["stderr"]
    return rej[key]


def test_bad_images_and_stamps_do_not_stop_the_calibration(bad):
    assert bad["rc"] == 0, bad["stderr"][-3000:]
    assert (bad["out"] / "calibration.yaml").is_file()
    obs, rej = _rejected(bad)
    assert len(obs["observations"]) == 32 - 4, "dark, blurred, out-of-view and NaN images are not used"
    assert "images not used:" in bad["stderr"]


def test_dark_image_is_named(bad):
    assert "too dark" in _reason(bad, DARK)


def test_blurred_image_is_named(bad):
    reason = _reason(bad, BLURRED)
    assert "blurred" in reason or "indistinct" in reason or "no 9x6 checkerboard" in reason, reason


def test_board_partly_out_of_view_is_named(bad):
    reason = _reason(bad, PARTLY)
    assert "border" in reason or "no 9x6 checkerboard" in reason, reason


def test_duplicate_image_stamp_is_skipped_and_counted(bad):
    assert "warning: 1 images with a duplicate stamp were skipped" in bad["stderr"], bad["stderr"]


def test_duplicate_out_of_order_and_nan_joint_states(bad):
    m = re.search(r"warning: joint states: (\d+) duplicate stamps dropped, (\d+) out of order \(sorted\), "
                  r"(\d+) NaN/inf refused", bad["stderr"])
    assert m, bad["stderr"]
    dup, order, nan = map(int, m.groups())
    assert dup >= 5 and order >= 5 and nan >= 4, m.group(0)
    reason = _reason(bad, NAN_IMAGE)   # no finite angle near that image: not used, and said so
    assert "joint state" in reason, reason


def test_camera_that_never_sees_the_board(sim, tmp_path):
    def images(cam, k, msg):
        if cam == "cam1":   # lens cap on
            return [with_pixels(msg, np.full((msg.height, msg.width), 3, np.uint8))]
        return [msg]
    bag = rewrite(sim["bag"], str(tmp_path / "capped.bag"), image_fn=images)
    rc, so, se = calibrate("--bag", bag, "--config", sim["config"], "--output", tmp_path / "o")
    assert rc == 1, se
    assert "cam1" in se and ("no usable image" in se or "0 usable image" in se), se
    assert "16 image(s) of cam1" in se, se               # each listed with its reason
    obs = turntable_calibration_files.load_observations(str(tmp_path / "o" / "observations.yaml"))
    assert len(obs["observations"]) == 16                 # cam0's detections are kept, not lost
    assert not (tmp_path / "o" / "calibration.yaml").exists()


@pytest.mark.parametrize("square, corners, key", [
    ("fifty", "[9, 6]", "board.square_size"),
    ("0.05", "[9]", "board.inner_corners"),
    ("0.05", "nine", "board.inner_corners"),
    ("-0.05", "[9, 6]", "board.square_size"),
])
def test_config_with_a_wrong_type_is_named(sim, tmp_path, square, corners, key):
    cfg = write_config(tmp_path / "bad.yaml", square=square, corners=corners)
    rc, so, se = calibrate("--bag", sim["bag"], "--config", cfg, "--output", tmp_path / "o")
    assert rc == 2, se
    assert key in se and "bad.yaml" in se, se
    assert not (tmp_path / "o").exists()


def test_calibration_node_with_a_wrong_type_exits_naming_the_key(nodes, rospy_client, sim, tmp_path):
    cfg = write_config(tmp_path / "bad.yaml", square="fifty")
    p = nodes.rosrun("calibration_node_bad", "turntable_calibration", "calibration_node",
                     "__name:=calibration_node_bad", "_config:=" + cfg, "_output_dir:=" + str(tmp_path / "o"))
    harness.wait_for(lambda: not p.alive(), 30.0, "the node to refuse the config")
    assert p.proc.returncode != 0
    assert "board.square_size" in p.output(), p.output()


def test_calibration_node_refuses_a_result_file_as_its_config(nodes, rospy_client, sim, tmp_path):
    result = tmp_path / "result" / "calibration.yaml"   # a result file as ~config: refused in words
    result.parent.mkdir()
    result.write_text("turntable_frame: turntable_platform\ncameras:\n  cam0:\n    image_width: 1920\n"
                      "    image_height: 1080\n    camera_matrix: [1200, 0, 960, 0, 1200, 540, 0, 0, 1]\n")
    p = nodes.rosrun("calibration_node_result", "turntable_calibration", "calibration_node",
                     "__name:=calibration_node_result", "_config:=" + str(result), "_output_dir:=" + str(tmp_path / "o2"))
    harness.wait_for(lambda: not p.alive(), 30.0, "the node to refuse the result file")
    assert p.proc.returncode != 0
    assert "this is a calibration result" in p.output() and "config/solver.yaml" in p.output(), p.output()


def test_sequencer_refuses_a_grid_beyond_the_soft_limits(ros_master, tmp_path):
    rig = os.path.join(ROOT, "config", "rig_nominal.yaml")
    data = yaml.safe_load(open(rig))
    data["turntable"]["soft_limits_deg"]["outer"] = [-3.0, 3.0]    # the paper grid needs ±4.5° and -31°
    bad = tmp_path / "rig.yaml"
    bad.write_text(yaml.safe_dump(data))
    r = subprocess.run(["rosrun", "capture_sequencer", "sequencer", "--plan", "paper", "--rig", str(bad), "--dry-run"],
                       env=dict(ros_master.env), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "soft limit" in r.stderr and "outer" in r.stderr, r.stderr
