"""Issue 21: on the real path, still images are paired, images exposed during a move are refused.
Issue 31: the preflight runs through on the real path, against both emulated controllers (ESP301 and
PI GCS on a pty) with file cameras; its table is printed into the test output.

The real path as a new user runs it: scripts/real_rig.py with the turntable driver on the serial
backend against the ESP301 emulator on a pty, two OpenCV camera nodes reading image files (the
paper sweep's frames, rendered beforehand by rig_sim at the plan's poses), the paper plan; then
calibrate_bag on the sweep's bag. None of the 32 still images may be refused as moving, with the emulator
reporting a standstill velocity dither of ±0.02°/s. A capture triggered while the
turntable moves (driver + file camera, no sequencer) is still refused, by the angles.

    source scripts/env.sh
    /usr/bin/python3 -m pytest -p no:cacheprovider -v test/test_real_path_pairing.py
"""
import os
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

import harness

ROOT = harness.ROOT
PY = "/usr/bin/python3"


env = harness.offline_env


def run(cmd, timeout, extra_env=None):
    return harness.run_offline(cmd, timeout, merge=True, extra_env=extra_env)


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    """The paper sweep's 32 frames as PNG files, one numbered sequence per camera, in plan order
    (the order the sequencer triggers each camera): what a file camera delivers capture by capture."""
    harness.require_built("rig_sim", "rig_camera", "turntable_driver", "capture_sequencer", "turntable_calibration")
    import rosbag
    import cv2
    d = tmp_path_factory.mktemp("real_path")
    bag = d / "render.bag"
    rc, out = run([PY, os.path.join(ROOT, "scripts", "make_sim_bag.py"), "--plan", "paper", "--output", bag,
                   "--no-capture-log", "--quiet", "--seed", 5], 180)
    assert rc == 0, out
    counts = {}
    with rosbag.Bag(str(bag)) as b:
        for topic, msg, _ in b.read_messages(topics=["/cam0/image_raw", "/cam1/image_raw"]):
            cam = topic.split("/")[1]
            assert msg.encoding == "mono8", msg.encoding
            img = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.step)[:, :msg.width]
            k = counts.get(cam, 0)
            assert cv2.imwrite(str(d / ("%s_%03d.png" % (cam, k))), img)
            counts[cam] = k + 1
    bag.unlink()
    assert counts == {"cam0": 16, "cam1": 16}, counts
    return d


class Emulator:
    def __init__(self, d, dither, kind="esp301"):
        self.link, self.ctl = str(d / kind), str(d / (kind + ".ctl"))
        for p in (self.link, self.ctl):
            if os.path.lexists(p):
                os.unlink(p)
        cmd = ["rosrun", "turntable_driver", kind + "_emulator", "--link", self.link, "--control", self.ctl]
        if dither:
            cmd += ["--velocity-dither-deg-s", str(dither)]
        self.proc = harness.Process("esp301_emulator_%s" % d.name, cmd, env())
        harness.wait_for(lambda: os.path.exists(self.ctl) or not self.proc.alive(), 20.0, "the emulator")
        assert self.proc.alive(), self.proc.output()

    def stop(self):
        self.proc.stop()


def turntable_config(d, link, backend="serial"):
    cfg = yaml.safe_load(open(os.path.join(ROOT, "config", "turntable.yaml")))
    cfg["backend"] = backend
    cfg["pi_gcs" if backend == "pi_gcs" else "serial"]["port"] = link
    path = d / "turntable.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def stats(observations):
    obs = yaml.safe_load(open(str(observations)))
    return {c["name"]: c["stats"] for c in obs["cameras"]}, obs.get("rejected", [])


def test_paper_sweep_on_the_real_path_refuses_no_still_image(frames, tmp_path):
    # With the emulator's standstill velocity dither: the harder case (a reported velocity that is
    # never zero at rest) on top of the (the next move's first samples around the image).
    dither = 0.02
    t0 = time.time()
    emu = Emulator(tmp_path, dither)
    try:
        cfg = {
            "master_port": 0, "use_master": "",
            "turntable": {"config": str(turntable_config(tmp_path, emu.link)), "backend": "serial", "port": emu.link},
            "cameras": [{"name": c, "device": str(frames / ("%s_%%03d.png" % c))} for c in ("cam0", "cam1")],
            "calibration": os.path.join(ROOT, "config", "solver.yaml"),
            "rig": os.path.join(ROOT, "config", "rig_nominal.yaml"),
            "plan": "paper",
        }
        cfg_path = tmp_path / "real_rig.yaml"
        cfg_path.write_text(yaml.safe_dump(cfg))
        out = tmp_path / "run"
        rc, log = run([PY, os.path.join(ROOT, "scripts", "real_rig.py"), "--config", cfg_path, "--output", out,
                      "--no-report"],
                      300, {"ROS_HOME": str(tmp_path / "roshome")})
    finally:
        emu.stop()
    t_sweep = time.time() - t0
    assert (out / "sweep.bag").is_file(), log[-4000:]
    # The live calibration node: every image paired.
    live, live_rejected = stats(out / "results" / "observations.yaml")
    assert rc == 0, log[-4000:]
    for cam in ("cam0", "cam1"):
        assert live[cam]["rejected_moving"] == 0 and live[cam]["used"] == 16, (cam, live[cam], live_rejected)
    # calibrate_bag on the sweep's bag: the same.
    rc, log = run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", out / "sweep.bag", "--config",
                   os.path.join(ROOT, "config", "solver.yaml"), "--output", tmp_path / "offline"], 300)
    offline, rejected = stats(tmp_path / "offline" / "observations.yaml")
    assert rc == 0, log[-4000:]
    for cam in ("cam0", "cam1"):
        assert offline[cam]["rejected_moving"] == 0, (cam, offline[cam], rejected)
        assert offline[cam]["used"] == 16, (cam, offline[cam], rejected)
    print("real path, paper plan, dither %.2f deg/s: sweep + live solve %.1f s, total %.1f s"
          % (dither, t_sweep, time.time() - t0))


def test_capture_during_a_move_is_refused_by_the_angles(frames, tmp_path):
    """Driver (serial, emulator with velocity dither) + one file camera; a bag of joint states and
    images; three captures while a 6° move runs, three after it settled."""
    # The client (move, captures) runs in a process of its own against this test's master: rospy
    # can be initialised once per process, and the pytest process's client is the session's.
    emu = Emulator(tmp_path, 0.02)
    master = harness.RosMaster()
    procs = []
    try:
        cfg = turntable_config(tmp_path, emu.link)
        procs.append(master.rosrun("driver", "turntable_driver", "turntable_driver_node", "_config:=%s" % cfg,
                                   "_backend:=serial", "_port:=" + emu.link))
        procs.append(master.rosrun("cam0", "rig_camera", "camera_node", "_camera_name:=cam0", "_backend:=opencv",
                                   "_device:=" + str(frames / "cam0_%03d.png")))
        bag = tmp_path / "motion.bag"
        rec = master.start("record", ["rosbag", "record", "-O", str(bag), "/turntable/joint_states",
                                      "/cam0/image_raw", "/cam0/camera_info"])
        procs.append(rec)
        c = subprocess.run([PY, os.path.join(os.path.dirname(os.path.abspath(__file__)), "motion_capture_client.py")],
                           env=master.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=120)
        out = c.stdout.decode("utf-8", "replace")
        assert c.returncode == 0, out + "\n".join(p.output() for p in procs)
        import json
        stamps = json.loads(out.strip().splitlines()[-1])
        moving_stamps, still_stamps = stamps["moving"], stamps["still"]
        assert moving_stamps[-1] < stamps["settled"], "the captures must fall in the move"
    finally:
        for p in reversed(procs):
            p.stop()
        master.shutdown()
        emu.stop()
    assert bag.is_file()
    cfg = tmp_path / "solver.yaml"
    solver = yaml.safe_load(open(os.path.join(ROOT, "config", "solver.yaml")))
    solver["cameras"] = [c for c in solver["cameras"] if c["name"] == "cam0"]
    cfg.write_text(yaml.safe_dump(solver))
    rc, log = run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", bag, "--config", cfg, "--output",
                   tmp_path / "offline"], 120)
    # 3 still images are too few for a solve of their own; what matters is which were refused and why.
    assert "the turntable moved during the exposure window (evidence: angles)" in log, log
    st, rejected = stats(tmp_path / "offline" / "observations.yaml")
    assert st["cam0"]["rejected_moving"] == 3 and st["cam0"]["used"] == 3, (st, rejected)
    refused = sorted(r["stamp"] for r in rejected if "moved" in r["reason"])
    np.testing.assert_allclose(refused, moving_stamps, atol=1e-6)
    assert all("evidence: angles" in r["reason"] for r in rejected if "moved" in r["reason"]), rejected


@pytest.mark.parametrize("controller", ["esp301", "pi_gcs"])
def test_preflight_runs_through_on_the_real_path(frames, tmp_path, controller):
    """real_rig.py --preflight: the driver on the emulated controller, one OpenCV camera node per
    camera reading its first pose's frame (a file camera delivers the same still scene at every
    trigger), the paper plan. The preflight drives its moves and exposures, measures and judges;
    the emulators report exact angles at rest (no encoder noise to measure), the file cameras a
    perfectly still scene."""
    backend = "serial" if controller == "esp301" else "pi_gcs"
    emu = Emulator(tmp_path, 0.02 if controller == "esp301" else 0, kind=controller)
    try:
        cfg = {
            "master_port": 0, "use_master": "",
            "turntable": {"config": str(turntable_config(tmp_path, emu.link, backend)), "backend": backend,
                          "port": emu.link},
            "cameras": [{"name": c, "device": str(frames / ("%s_000.png" % c))} for c in ("cam0", "cam1")],
            "calibration": os.path.join(ROOT, "config", "solver.yaml"),
            "rig": os.path.join(ROOT, "config", "rig_nominal.yaml"),
            "plan": "paper",
            # shorter than the defaults: the emulators neither ring nor have noise to measure
            "preflight": {"captures": 4, "steps_per_axis": 1, "hold_s": 3.0, "trace_s": 1.5},
        }
        cfg_path = tmp_path / "real_rig.yaml"
        cfg_path.write_text(yaml.safe_dump(cfg))
        out = tmp_path / "run"
        t0 = time.time()
        rc, log = run([PY, os.path.join(ROOT, "scripts", "real_rig.py"), "--config", cfg_path, "--output", out,
                       "--preflight"], 300, {"ROS_HOME": str(tmp_path / "roshome")})
    finally:
        emu.stop()
    print("preflight on the %s emulator with file cameras (%.0f s):\n%s" % (controller, time.time() - t0,
                                                                         log[log.find("=== Preflight"):]))
    assert "=== Preflight ===" in log, log[-4000:]
    pre = yaml.safe_load(open(out / "preflight" / "preflight.yaml"))["preflight"]
    assert rc == (0 if pre["verdict"] == "go" else 5), log[-3000:]
    m = pre["measured"]
    for ax in m["axes"]:
        assert ax["noise"]["measured"], ax
        assert len(ax["moves"]) == 2 and all(mv["success"] for mv in ax["moves"]), ax["moves"]
        assert all(abs(mv["reached_error_arcsec"]) < 0.1 for mv in ax["moves"]), ax["moves"]
    for c in m["cameras"]:
        assert c["captures"] == 4 and c["failed"] == 0, c
        assert c["board"]["seen"] and c["board"]["corners"] == 54, c
        assert c["clock"]["bracketed"] and abs(c["clock"]["upper_ms"]) < 10.0, c["clock"]
        assert c["corner_noise"]["measured"] and c["corner_noise"]["max_shift_px"] < 0.01, c["corner_noise"]
    # the plan predicted with what was measured, beside what was assumed
    assert pre["plan"]["assumed"]["camera_to_camera"] and pre["plan"]["measured"]["camera_to_camera"], pre["plan"]
