#!/usr/bin/python3
"""Writes an N-camera sim world (the truth) and the matching nominal rig (for planning).

    bench/make_sim_world.py --cameras 8 --world /tmp/w8.yaml --rig /tmp/r8.yaml [--seed 5]

The cameras sit on a ring of --radius-mm around the platform origin, turned about the platform's
Y axis (the outer axis at zero angles) to headings spread evenly over ±--spread-deg, so that the
outer axis brings each in turn to face the board. Each true camera differs from the data sheet
(3.6 mm / 3 µm) and from its nominal mount by a few per cent / a few mm and tenths of a degree;
distortion is a plumb_bob lens like config/sim_world.yaml's (k3 -0.05: no fold-back). The rest of
the world (turntable errors, board, sensor model) is taken from --base (config/sim_world.yaml).
"""
import argparse
import math
import os
import sys

import numpy as np
import turntable_calibration_py as tcp
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def flow(v):
    return "[" + ", ".join("%.6f" % x if isinstance(x, float) else str(x) for x in v) + "]"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cameras", type=int, default=8)
    ap.add_argument("--world", required=True, help="sim world YAML to write (truth)")
    ap.add_argument("--rig", required=True, help="nominal rig YAML to write (planning)")
    ap.add_argument("--base", default=os.path.join(ROOT, "config", "sim_world.yaml"))
    ap.add_argument("--base-rig", default=os.path.join(ROOT, "config", "rig_nominal.yaml"))
    ap.add_argument("--spread-deg", type=float, default=60.0)
    ap.add_argument("--radius-mm", type=float, default=60.0)
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args(argv)
    n = args.cameras
    if n < 1:
        ap.error("--cameras must be at least 1")
    rng = np.random.default_rng(args.seed)
    with open(args.base) as f:
        base = yaml.safe_load(f)
    with open(args.base_rig) as f:
        base_rig = yaml.safe_load(f)
    image = base["cameras"][0]["image"]
    headings = np.linspace(-args.spread_deg, args.spread_deg, n) if n > 1 else np.array([0.0])
    f_nom = 3.6e-3 / 3.0e-6
    world_lines = ["# %d-camera sim world written by bench/make_sim_world.py (seed %d)." % (n, args.seed),
                   "seed: %d" % base.get("seed", 1), "turntable:"]
    for k, v in base["turntable"].items():
        world_lines.append("  %s: %s" % (k, v))
    b = base["board"]
    world_lines += ["board:", "  inner_corners: %s" % flow(b["inner_corners"]),
                    "  square_size: %s" % b["square_size"], "  margin: %s" % b["margin"],
                    "  T_base_board:", "    translation: %s" % flow(b["T_base_board"]["translation"]),
                    "    rpy_deg: %s" % flow(b["T_base_board"]["rpy_deg"]), "cameras:"]
    rig = {"cameras": {}, "board": base_rig["board"], "turntable": base_rig["turntable"],
           "planning": base_rig.get("planning", {})}
    sx, sy = args.width / 1920.0, args.height / 1080.0
    for i, h in enumerate(headings):
        name = "cam%d" % i
        hr = math.radians(h)
        r = args.radius_mm * 1e-3
        t_nom = np.array([r * math.sin(hr), 0.0, r * math.cos(hr) - r])
        R_nom = tcp.poseFromRpy([0.0, 0.0, 0.0], 0.0, hr, 0.0)[:3, :3]
        dz, dy, dx = (math.radians(rng.normal(0, s)) for s in (0.3, 0.5, 0.3))
        dR = tcp.poseFromRpy([0.0, 0.0, 0.0], dx, dy, dz)[:3, :3]
        R_true = R_nom @ dR
        t_true = t_nom + rng.normal(0, 0.003, 3)
        fx = f_nom * (1.045 + rng.normal(0, 0.01))
        fy = fx * (1 + rng.normal(0, 0.0007))
        cx = (args.width - 1) / 2.0 + rng.normal(0, 4)
        cy = (args.height - 1) / 2.0 + rng.normal(0, 4)
        dist = [-0.41 + rng.normal(0, 0.01), 0.24 + rng.normal(0, 0.01), rng.normal(0, 0.0005),
                rng.normal(0, 0.0005), -0.05]
        world_lines += [
            "  - name: %s" % name,
            "    width: %d" % args.width, "    height: %d" % args.height,
            "    fx: %.4f" % fx, "    fy: %.4f" % fy, "    cx: %.4f" % cx, "    cy: %.4f" % cy,
            "    distortion: %s" % flow(dist),
            "    T_platform_camera:",
            "      translation: %s" % flow([float(x) for x in t_true]),
            "      rpy_deg: %s" % flow([math.degrees(a) for a in tcp.rpyFromRotation(R_true)]),
            "    image:"]
        for k, v in image.items():
            world_lines.append("      %s: %s" % (k, v))
        rig["cameras"][name] = {
            "image_width": args.width, "image_height": args.height, "focal_length_mm": 3.6,
            "pixel_size_um": 3.0, "trigger": True,
            "T_platform_camera": {"translation_m": [round(float(x), 3) for x in t_nom],
                                  "rpy_deg": [0.0, round(float(h), 3), 0.0]}}
    del sx, sy
    with open(args.world, "w") as f:
        f.write("\n".join(world_lines) + "\n")
    with open(args.rig, "w") as f:
        f.write("# Nominal rig of %s (written by bench/make_sim_world.py)\n" % os.path.basename(args.world))
        yaml.safe_dump(rig, f, default_flow_style=None, sort_keys=False)
    print("wrote %s (%d cameras, headings %s deg) and %s" % (args.world, n, ", ".join("%.1f" % h for h in headings),
                                                            args.rig), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
