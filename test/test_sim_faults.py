"""make_sim_bag's faults (issue 29: --move-board, --knock-camera, --encoder-scale) in the bag it writes.
No roscore; four images per bag, a few seconds in all.

    source install/setup.bash
    /usr/bin/python3 -m pytest -p no:cacheprovider -v test/test_sim_faults.py

Every image's noise is seeded by its index, so an image rendered with the clean world is the same,
pixel for pixel, as in the clean bag: before a fault the images must be equal, after it they must
differ. The encoder fault is the clean bag of the TRUE angles (the planned ones / 1.01) with the
joint states of the planned ones. The truth file names each fault (`injected:`). What each fault does
to the geometry (the 5 mm, the 360", the scale) is src/rig_sim/test/test_faults.cpp.
"""
import math
import os
import subprocess

import numpy as np
import pytest
import turntable_calibration_files

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WORLD = os.path.join(ROOT, "config", "sim_world.yaml")
# Two cam0 images, then two cam1 images (the paper plan's kind of angles, rad).
POSES = [("cam0", -0.0785, -0.0785), ("cam0", 0.0262, 0.0262), ("cam1", -0.3895, -0.0792), ("cam1", -0.4942, 0.0256)]


def env():
    e = dict(os.environ)
    e["PATH"] = "/usr/bin:/bin:" + e.get("PATH", "")
    e.pop("ROS_MASTER_URI", None)
    return e


def render(tmp, name, poses=POSES, extra=()):
    """Renders `poses` into tmp/name.bag (seed 3, one thread) with the truth file; returns (images, joint
    states, truth): images in bag order, joint states as (stamp, outer, inner) arrays, stamps of the images."""
    import rosbag
    from cv_bridge import CvBridge
    poses_file = tmp / (name + ".poses.txt")
    poses_file.write_text("".join("%s %.12f %.12f board0\n" % p for p in poses))
    bag, truth = tmp / (name + ".bag"), tmp / (name + ".truth.yaml")
    cmd = ["rosrun", "rig_sim", "make_sim_bag", "--world", WORLD, "--poses", str(poses_file), "--output", str(bag),
           "--truth", str(truth), "--seed", "3", "--threads", "1", "--quiet"] + list(extra)
    p = subprocess.run(cmd, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=120)
    assert p.returncode == 0, p.stderr.decode()
    bridge = CvBridge()
    images, stamps, js = [], [], []
    with rosbag.Bag(str(bag)) as b:
        for topic, msg, _ in b.read_messages():
            if topic.endswith("/image_raw"):
                images.append((topic.split("/")[1], bridge.imgmsg_to_cv2(msg, "mono8")))
                stamps.append(msg.header.stamp.to_sec())
            elif topic == "/turntable/joint_states":
                js.append((msg.header.stamp.to_sec(), msg.position[0], msg.position[1]))
    return images, np.array(stamps), np.array(js), turntable_calibration_files.load_truth(str(truth))


def same(a, b):
    return a[0] == b[0] and np.array_equal(a[1], b[1])


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    return render(tmp_path_factory.mktemp("clean"), "clean")


def test_clean_bag_has_no_faults(clean):
    assert clean[3].injected == []
    assert [c for c, _ in clean[0]] == ["cam0", "cam0", "cam1", "cam1"]


def test_move_board_changes_every_image_from_the_one_given(clean, tmp_path):
    images, _, _, truth = render(tmp_path, "moved", extra=["--move-board", "1:0,0,0,5,0,0"])
    assert same(images[0], clean[0][0])
    for i in (1, 2, 3):  # both cameras see the moved board
        assert not same(images[i], clean[0][i]), i
    (f,) = truth.injected
    assert f["kind"] == "move_board" and f["from_image"] == 1 and f["frame"] == "board"
    assert f["placement"] == "board0" and f["translation_mm"] == [5, 0, 0]
    before, after = np.reshape(f["pose_before"], (4, 4)), np.reshape(f["pose_after"], (4, 4))
    assert np.allclose(before, np.reshape(truth.board["T_base_board"], (4, 4)))  # the truth is the first image's
    assert np.allclose(after[:3, 3] - before[:3, 3], before[:3, 0] * 0.005, atol=1e-12)


def test_knock_camera_changes_only_that_cameras_images_from_its_image_given(clean, tmp_path):
    images, _, _, truth = render(tmp_path, "knocked", extra=["--knock-camera", "cam1:1:360,0,0,0,0,0"])
    for i in (0, 1, 2):
        assert same(images[i], clean[0][i]), i
    assert not same(images[3], clean[0][3])
    (f,) = truth.injected
    assert f["kind"] == "knock_camera" and f["camera"] == "cam1" and f["from_camera_image"] == 1
    assert f["from_image"] == 3 and f["frame"] == "camera"
    cam1 = next(c for c in truth.cameras if c.name == "cam1")
    assert np.allclose(np.reshape(f["pose_before"], (4, 4)), cam1.T_platform_camera)  # the truth is before the knock
    D = np.linalg.inv(np.reshape(f["pose_before"], (4, 4))) @ np.reshape(f["pose_after"], (4, 4))
    assert math.degrees(math.acos(min(1.0, (np.trace(D[:3, :3]) - 1) / 2))) * 3600 == pytest.approx(360, abs=1e-3)


def settled_readings(stamps, js):
    """Mean outer / inner reading over the 0.1 s before each image's stamp."""
    out = []
    for t in stamps:
        w = js[(js[:, 0] > t - 0.1) & (js[:, 0] <= t)]
        out.append(w[:, 1:].mean(axis=0))
    return np.array(out)


def test_encoder_reading_large_renders_the_true_angle(tmp_path):
    images, stamps, js, truth = render(tmp_path, "scaled", extra=["--encoder-scale", "outer:0.01"])
    # The same images as a clean bag whose turntable stood at the true outer angles q / 1.01 (to a
    # few pixels 1 DN apart: the last of the settling ringing, ~0.02", is scaled too), far from the
    # clean bag's at the planned q (tens of thousands of pixels) ...
    true_poses = [(c, o / 1.01, i) for c, o, i in POSES]
    images_t, stamps_t, js_t, _ = render(tmp_path, "true_angles", poses=true_poses)
    images_q = render(tmp_path, "planned_angles")[0]
    for a, b, q in zip(images, images_t, images_q):
        d = np.abs(a[1].astype(int) - b[1].astype(int))
        assert a[0] == b[0] and d.max() <= 1 and (d > 0).sum() < 100
        assert (a[1] != q[1]).sum() > 10000
    # ... while its joint states report the planned q: 1 % larger than the true angle.
    r, r_t = settled_readings(stamps, js), settled_readings(stamps_t, js_t)
    planned = np.array([[o, i] for _, o, i in POSES])
    noise = math.radians(3.0 / 3600)  # a few times the encoder noise of a 0.1 s mean
    assert np.allclose(r, planned, atol=noise)
    assert np.allclose(r_t[:, 0] * 1.01, r[:, 0], atol=noise)
    assert np.allclose(r_t[:, 1], r[:, 1], atol=noise)
    (f,) = truth.injected
    assert f["kind"] == "encoder_scale" and f["axis"] == "outer" and f["reading_scale"] == 0.01
    # The truth's turntable in the core's convention (true = reading x (1 + outer_scale)).
    assert truth.turntable["outer_scale"] == pytest.approx(1 / 1.01 - 1, abs=1e-15)


def test_a_fault_beyond_the_bag_is_refused(tmp_path):
    poses_file = tmp_path / "p.txt"
    poses_file.write_text("".join("%s %.12f %.12f board0\n" % p for p in POSES))
    for bad in (["--move-board", "4:0,0,0,5,0,0"], ["--knock-camera", "cam0:2:360,0,0,0,0,0"],
                ["--move-board", "1:0,0,5"], ["--encoder-scale", "middle:0.01"]):
        p = subprocess.run(["rosrun", "rig_sim", "make_sim_bag", "--world", WORLD, "--poses", str(poses_file),
                            "--output", str(tmp_path / "x.bag"), "--quiet"] + bad, env=env(),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=60)
        assert p.returncode == 2, bad
        assert b"expected" in p.stderr or b"only" in p.stderr, p.stderr
