"""The capture log and damaged bags (issue 13), no roscore.

- The typed capture log (turntable_calibration_msgs/CaptureRecord) and the old one (SequencerProgress,
  state "captured", JSON details in `message`, as bags recorded before it hold) read the same:
  capture_sequencer.bagio gives the same records, calibrate_bag the same placement for every image.
  The old form is built here from the new one, field by field as the old writers wrote it.
- A damaged bag in a folder whose name holds a quote (and a space) is reindexed by the one helper,
  turntable_calibration's reindex_bag, for calibrate_bag (a temporary copy, removed afterwards) and
  for the sequencer's bagio (in place, the original kept as <stem>.orig.bag).
"""
import json
import math
import os

import pytest
import yaml

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WORLD = os.path.join(ROOT, "config", "sim_world_placements.yaml")
CONFIG = """
board: {inner_corners: [9, 6], square_size: 0.05, name: near}
placements:
  - {name: far}
cameras:
  - {name: cam0, image_topic: /cam0/image_raw, focal_length_mm: 3.6, pixel_size_um: 3.0, fixed: [k3]}
  - {name: cam1, image_topic: /cam1/image_raw, focal_length_mm: 3.6, pixel_size_um: 3.0, fixed: [k3]}
"""


def run(cmd, timeout=300):
    return harness.run_offline(cmd, timeout)


def to_old_form(src, dst):
    """The bag with its capture log written as SequencerProgress + JSON (the form before CaptureRecord)."""
    import rosbag
    from turntable_calibration_msgs.msg import SequencerProgress
    n = 0
    with rosbag.Bag(str(src)) as inp, rosbag.Bag(str(dst), "w") as out:
        for topic, msg, t in inp.read_messages():
            if topic == "/sequencer/capture_log":
                assert msg._type == "turntable_calibration_msgs/CaptureRecord", msg._type
                old = SequencerProgress()
                old.header = msg.header
                old.pose_index, old.pose_count, old.camera = msg.pose_index, msg.pose_count, msg.camera
                old.outer, old.inner, old.segment = msg.outer, msg.inner, msg.segment
                old.elapsed, old.remaining, old.state = msg.elapsed, msg.remaining, "captured"
                old.message = json.dumps({
                    "format": 1, "key": msg.key, "pose_id": msg.pose_id, "plan_digest": msg.plan_digest,
                    "image_seq": msg.image_seq, "image_stamp_ns": msg.header.stamp.to_nsec(),
                    "triggered": msg.triggered, "measured_outer": msg.measured_outer,
                    "measured_inner": msg.measured_inner, "settle_stamp_ns": msg.settle_stamp.to_nsec(),
                    "attempts": msg.attempts})
                out.write(topic, old, t)
                n += 1
            else:
                out.write(topic, msg, t)
    assert n > 0
    return dst


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("capture_log")
    poses = d / "poses.txt"
    with open(poses, "w") as f:
        for seg in ("near", "far"):
            for cam, centre in (("cam0", 0.0), ("cam1", -30.7)):
                for i in (-1, 0, 1):
                    for j in (-1, 0, 1):
                        f.write("%s %.9f %.9f %s\n" % (cam, math.radians(centre + 3.0 * i), math.radians(3.0 * j), seg))
    new = d / "typed.bag"
    rc, so, se = run(["rosrun", "rig_sim", "make_sim_bag", "--world", WORLD, "--poses", poses, "--output", new,
                      "--seed", "7", "--quiet"])
    assert rc == 0, se
    (d / "config.yaml").write_text(CONFIG)
    return {"dir": d, "new": new, "old": to_old_form(new, d / "old_json.bag"), "config": d / "config.yaml"}


def placements_of(out):
    obs = yaml.safe_load(open(out / "observations.yaml"))
    names = [p["name"] for p in obs["placements"]]
    return {(o["camera"], round(float(o["stamp"]), 6)): names[o["placement"]] if isinstance(o["placement"], int)
            else o["placement"] for o in obs["observations"]}


def test_old_json_capture_log_reads_as_the_typed_one(bags):
    from capture_sequencer import bagio
    plan_new, rec_new, r1 = bagio.read_capture_log(str(bags["new"]))
    plan_old, rec_old, r2 = bagio.read_capture_log(str(bags["old"]))
    assert not r1 and not r2 and plan_new == plan_old
    assert len(rec_new) == 36
    for a, b in zip(rec_new, rec_old):
        b = dict(b)
        assert b.pop("format") == 1
        assert a == b
    assert {r["segment"] for r in rec_new} == {"near", "far"}
    # calibrate_bag: the same placement for every image, from either form
    outs = {}
    for k in ("new", "old"):
        outs[k] = bags["dir"] / ("out_" + k)
        rc, so, se = run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", bags[k], "--config",
                          bags["config"], "--output", outs[k], "--no-report"])
        assert rc == 0, se[-3000:]
    pa, pb = placements_of(outs["new"]), placements_of(outs["old"])
    assert pa == pb and len(pa) == 36
    assert sorted(set(pa.values())) == ["far", "near"]
    assert sum(v == "far" for v in pa.values()) == 18


def damaged_copy(src, dst):
    """What a killed recorder leaves: the file cut short, the header's index position still 0."""
    data = bytearray(open(src, "rb").read()[: int(os.path.getsize(src) * 0.7)])
    i = data.find(b"index_pos=", 0, 4096)
    data[i + 10:i + 18] = b"\0" * 8
    open(dst, "wb").write(bytes(data))
    return dst


def test_damaged_bag_under_a_quoted_path_is_reindexed_by_the_one_helper(bags, tmp_path):
    d = tmp_path / "it's a \"run\" dir"
    d.mkdir()
    # calibrate_bag: a temporary reindexed copy, the input untouched, nothing left behind
    bag = damaged_copy(bags["old"], d / "run's.bag")
    before = open(bag, "rb").read()
    out = d / "out"
    rc, so, se = run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", bag, "--config", bags["config"],
                      "--output", out, "--no-report"])
    # (what 70 % of this short sweep leaves may be too little to solve: the detections are what counts here)
    assert rc in (0, 1) and (out / "observations.yaml").is_file(), se[-3000:]
    assert "not indexed" in se and "messages readable after reindexing" in se, se
    assert open(bag, "rb").read() == before
    assert not [n for n in os.listdir("/tmp") if n.startswith("calibrate_bag_")
                and os.path.getmtime(os.path.join("/tmp", n)) >= os.path.getmtime(bag)]
    assert 0 < len(placements_of(out)) < 36
    # the sequencer's resume path: reindexed in place by the same helper, the original kept
    from capture_sequencer import bagio
    plan, records, reindexed = bagio.read_capture_log(str(bag))
    assert reindexed and plan is not None and 0 < len(records) < 36
    assert open(os.path.splitext(str(bag))[0] + ".orig.bag", "rb").read() == before
    _, again, reindexed = bagio.read_capture_log(str(bag))
    assert not reindexed and again == records
    # the helper itself, on the command line
    rc, so, se = run(["rosrun", "turntable_calibration", "reindex_bag", d / "run's.orig.bag", d / "copy \"2\".bag"])
    assert rc == 0 and "messages" in so, se
    rc, so, se = run(["rosrun", "turntable_calibration", "reindex_bag", d / "missing.bag", d / "x.bag"])
    assert rc == 1 and "no such file" in se, se


def test_tools_list_their_flags_and_refuse_bad_ones(tmp_path):
    tools = [("turntable_calibration", "calibrate_bag", ["--bag", "--config", "--output", "--observations", "--threads"]),
             ("rig_sim", "make_sim_bag", ["--world", "--poses", "--output", "--encoding", "--no-capture-log"]),
             ("turntable_calibration_prediction", "predict_uncertainty", ["--request", "--answer"]),
             ("calibration_validation", "paper_validation", ["--sim-world", "--grid", "--trials"])]
    for pkg, tool, flags in tools:
        rc, so, se = run(["rosrun", pkg, tool, "--help"], timeout=60)
        assert rc == 0, (tool, se)
        for f in flags:
            assert f in so, (tool, f, so)
        rc, so, se = run(["rosrun", pkg, tool, "--no-such-flag"], timeout=60)
        assert rc == 2 and "no-such-flag" in se, (tool, rc, se)
    rc, so, se = run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", "x.bag", "--config", "c.yaml",
                      "--output", tmp_path / "o", "--threads", "many"], timeout=60)
    assert rc == 2 and "--threads" in se, se
    rc, so, se = run(["rosrun", "rig_sim", "make_sim_bag", "--world", "w", "--poses", "p", "--output", "o",
                      "--rate", "fast"], timeout=60)
    assert rc == 2 and "--rate" in se, se
    rc, so, se = run(["rosrun", "calibration_validation", "paper_validation", "--trials", "x"], timeout=60)
    assert rc == 2 and "--trials" in se, se
