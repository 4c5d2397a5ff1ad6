"""Issue "several board placements", offline: a sweep whose board is moved between two depths
(0.6 m and 1.2 m) is rendered into one bag (the capture log names each image's placement), and
calibrate_bag solves both placements jointly: one board pose each, the camera-to-camera transform
far better constrained than with one placement."""
import math
import os
import subprocess

import numpy as np
import turntable_calibration_files
import yaml
from calibration_validation import sim_truth

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

WORLD = os.path.join(ROOT, "config", "sim_world_placements.yaml")

CONFIG = """
board: {inner_corners: [9, 6], square_size: 0.05, name: near}
placements:
  - {name: far}
cameras:
  - {name: cam0, image_topic: /cam0/image_raw, focal_length_mm: 3.6, pixel_size_um: 3.0}
  - {name: cam1, image_topic: /cam1/image_raw, focal_length_mm: 3.6, pixel_size_um: 3.0}
"""


env = harness.offline_env


def test_two_placements_in_one_bag_are_solved_jointly(tmp_path):
    poses = tmp_path / "poses.txt"
    with open(poses, "w") as f:
        for seg in ("near", "far"):
            for cam, centre in (("cam0", 0.0), ("cam1", -30.7)):
                for i in range(-2, 3):
                    for j in (-1, 0, 1):
                        f.write("%s %.9f %.9f %s\n" % (cam, math.radians(centre + 3.0 * i), math.radians(3.0 * j), seg))
    bag = tmp_path / "two.bag"
    subprocess.run(["rosrun", "rig_sim", "make_sim_bag", "--world", WORLD, "--poses", str(poses), "--output",
                    str(bag), "--seed", "5", "--quiet"], env=env(), check=True, timeout=300)
    cfg = tmp_path / "solver.yaml"
    cfg.write_text(CONFIG)
    out = tmp_path / "out"
    r = subprocess.run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", str(bag), "--config", str(cfg),
                        "--output", str(out), "--no-report"], env=env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=300)
    text = r.stdout.decode("utf-8", "replace")
    assert r.returncode == 0, text[-3000:]
    cal = turntable_calibration_files.load_calibration(str(out / "calibration.yaml"))
    names = sorted(b.name for b in cal.boards)
    assert names == ["far", "near"], names
    for b in cal.boards:
        assert b.num_images == 30, (b.name, b.num_images)
    # Board poses against the truth: the near board 0.6 m away, the far one 1.2 m.
    world = yaml.safe_load(open(WORLD))
    truth = {p["name"]: p["T_base_board"]["translation"] for p in world["placements"]}
    for b in cal.boards:
        t = b.T_base_board[:3, 3]
        assert np.linalg.norm(t - np.array(truth[b.name])) < 2e-3, (b.name, t, truth[b.name])
    _, rel = sim_truth.report(str(out / "calibration.yaml"), WORLD)
    a, b, T, dR, dt, rs, ts = rel[0]
    for i in range(3):
        assert abs(dR[i]) < 4 * rs[i], (dR, rs)
        assert abs(dt[i]) < 4 * ts[i], (dt, ts)
    # Two depths break the trade between focal length and the offset along the optical axis:
    # the translation is known to a few hundredths of a millimetre (one placement: ~1 mm).
    print("two placements: rotation error %s arcsec (sigma %s), translation error %s mm (sigma %s)" % (
        np.round(dR * 180 / math.pi * 3600, 2), np.round(rs * 180 / math.pi * 3600, 2), np.round(dt * 1e3, 4),
        np.round(ts * 1e3, 4)))
    assert max(ts) < 1e-4, ts
