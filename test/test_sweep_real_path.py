"""Issue 32 on the real path: scripts/real_rig.py --record-only with the turntable driver on the
ESP301 (serial) or the PI GCS backend against its pty emulator and two free-running OpenCV file
cameras (`rate:` in real_rig.yaml), through a continuous plan of two short rows (a plan file with
`rows`). Each row's move runs at the row's speed on the controller (the emulator's own record of
the velocity setting each move ran at, VA / VEL), the joint states show it, and the sweep log and
the wanted cameras' frames land in the bag.

    source scripts/env.sh
    /usr/bin/python3 -m pytest -p no:cacheprovider -v test/test_sweep_real_path.py
"""
import json
import math
import os

import numpy as np
import pytest
import yaml

import harness
from test_real_path_pairing import Emulator, turntable_config
from test_sweep_sequencer import RIG, read_sweep_bag, write_plan

ROOT = harness.ROOT
PY = "/usr/bin/python3"
D = math.radians

ROWS = [("cam0", "outer", (-2.0, -1.5), (1.0, -1.5), 2.0, 0.5, ["cam0"]),
        ("cam1", "inner", (1.0, -1.5), (1.0, 1.0), 1.25, 0.5, ["cam1"])]


def write_frames(directory, n=4):
    import cv2
    os.makedirs(directory, exist_ok=True)
    for i in range(n):
        assert cv2.imwrite(os.path.join(directory, "frame_%03d.png" % i), np.full((48, 64), 40 * i, np.uint8))
    return os.path.join(directory, "frame_%03d.png")


@pytest.mark.parametrize("controller", ["esp301", "pi_gcs"])
def test_continuous_plan_on_the_real_path(tmp_path, controller):
    harness.require_built("turntable_driver", "rig_camera", "capture_sequencer")
    from turntable_driver.pty_emulator import send_control
    backend = "serial" if controller == "esp301" else "pi_gcs"
    plan = write_plan(tmp_path / "plan.yaml", ROWS)
    frames = write_frames(str(tmp_path / "frames"))
    emu = Emulator(tmp_path, 0, kind=controller)
    try:
        cfg = {
            "master_port": 0, "use_master": "",
            "turntable": {"config": str(turntable_config(tmp_path, emu.link, backend)), "backend": backend,
                          "port": emu.link},
            "cameras": [{"name": c, "device": frames, "rate": 10.0} for c in ("cam0", "cam1")],
            "calibration": os.path.join(ROOT, "config", "solver.yaml"),
            "rig": RIG,
            "plan": "--plan-file %s" % (tmp_path / "plan.yaml"),
        }
        cfg_path = tmp_path / "real_rig.yaml"
        cfg_path.write_text(yaml.safe_dump(cfg))
        out = tmp_path / "run"
        rc, log = harness.run_offline([PY, os.path.join(ROOT, "scripts", "real_rig.py"), "--config", cfg_path,
                                       "--output", out, "--record-only"], 180, merge=True,
                                      extra_env={"ROS_HOME": str(tmp_path / "roshome")})
        reply = send_control(emu.ctl, "state")
    finally:
        emu.stop()
    assert rc == 0, log[-4000:]
    assert "DONE: all 2 rows swept" in log and "calibrate_bag --bag" in log, log[-4000:]
    assert reply.startswith("ok"), reply
    state = json.loads(reply[3:])
    axes = ("1", "2")
    # the controller ran each row's move at its speed (deg/s), every other move at the configured 10 deg/s
    for row in plan.rows:
        k = 0 if row.axis == "outer" else 1
        target = math.degrees(row.depart[k])
        moves = [m for m in state[axes[k]]["moves"] if abs(m[0] - target) < 1e-6]
        assert moves and moves[-1][1] == pytest.approx(math.degrees(row.speed), abs=1e-6), (row.axis, state)
    assert state["1"]["moves"][0][1] == pytest.approx(10.0) and state["2"]["moves"][0][1] == pytest.approx(10.0)
    assert state["1"]["max_commanded_velocity"] <= 10.0 and state["2"]["max_commanded_velocity"] <= 10.0
    b = read_sweep_bag(str(out / "sweep.bag"))
    recs = b["records"]
    assert [(r["state"], r["row_index"]) for r in recs] == [("start", 1), ("end", 1), ("start", 2), ("end", 2)]
    js = b["js"]
    for k, row in enumerate(plan.rows):
        i = 0 if row.axis == "outer" else 1
        start, end = recs[2 * k]["start"], recs[2 * k + 1]["end"]
        lo, hi = sorted((row.start[i], row.end[i]))
        inside = js[(js[:, 1 + i] > lo) & (js[:, 1 + i] < hi) & (js[:, 0] >= start) & (js[:, 0] <= end)]
        assert len(inside) > 20, len(inside)
        slope = np.polyfit(inside[:, 0] - inside[0, 0], inside[:, 1 + i], 1)[0]
        assert abs(slope) == pytest.approx(row.speed, rel=0.02), (math.degrees(slope), math.degrees(row.speed))
        print("%s emulator, row %d (%s): planned %.4f deg/s, controller's setting %.4f, joint states %.4f deg/s"
              % (controller, k + 1, row.axis, math.degrees(row.speed),
                 [m for m in state[axes[i]]["moves"] if abs(m[0] - math.degrees(row.depart[i])) < 1e-6][-1][1],
                 math.degrees(abs(slope))))
        assert np.ptp(inside[:, 2 - i]) < 1e-9                     # the other axis stands still
        cam = row.camera
        f = np.array(b["frames"][cam])
        assert len(f) >= 0.6 * 10 * (end - start), (cam, len(f), end - start)
        # recorded while the row is open: from its start to the publication of its end record
        closed = recs[2 * k + 1]["stamp"]
        assert np.all((f >= start) & (f <= closed)), (cam, f[(f < start) | (f > closed)] - start, end - start)
    done = b["progress"][-1]
    assert done.state == "done" and "frames not recorded" in done.message, done.message
