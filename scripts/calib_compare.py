#!/usr/bin/python3
"""Errors of a calibration.yaml against the sim truth (make_sim_bag --truth FILE).

    scripts/calib_compare.py --calibration OUT/calibration.yaml --truth truth.yaml

Per camera: fx, fy, cx, cy (px) and the T_platform_camera error (rotation arcsec, translation mm),
each beside its reported 1-sigma; per camera pair (first camera -> each other): the error of the
camera-to-camera transform, rotation in arcsec and translation in mm. Also a library for the tests
and the benchmark (load_truth, load_calibration, compare).
"""
import argparse
import math
import sys

import numpy as np
import turntable_calibration_py as tcp
import yaml
import turntable_calibration_files

ARCSEC = math.pi / (180.0 * 3600.0)


def mat4(v):
    a = np.asarray(v, dtype=float)
    if a.size != 16:
        raise ValueError("expected 16 numbers, got %d" % a.size)
    return a.reshape(4, 4)


def rotation_vector(R):
    """Axis-angle vector of a (small or not) rotation matrix, rad (the core's rotationVector)."""
    return tcp.rotationVector(np.asarray(R, dtype=float))


def _camera_dict(cam):
    return {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy, "dist": [float(x) for x in cam.dist],
            "T": np.asarray(cam.T_platform_camera, dtype=float), "width": cam.width, "height": cam.height}


def load_truth(path):
    """The sim truth (make_sim_bag --truth), read by turntable_calibration_files."""
    t = turntable_calibration_files.load_truth(path)
    return {"cameras": {c.name: _camera_dict(c) for c in t.cameras}, "turntable": t.turntable, "board": t.board}


def load_calibration(path):
    """calibration.yaml -> {cameras: {name: {fx, fy, cx, cy, dist, T, sigma: {...}}}, pairs: [...]}
    (read by turntable_calibration_files: a camera it cannot use is an error, never dropped)."""
    c = turntable_calibration_files.load_calibration(path)
    cams = {}
    for cam in c.cameras:
        sig = {e.name: e.sigma for e in cam.intrinsics if e.sigma is not None}
        sig.update({"T." + e.name: e.sigma for e in cam.pose_parameters if e.sigma is not None})
        d = _camera_dict(cam)
        del d["width"], d["height"]
        d.update({"sigma": sig, "rms_px": cam.rms_px if cam.rms_px == cam.rms_px else None,
                  "num_images": c.raw["cameras"][cam.name].get("num_images")})
        cams[cam.name] = d
    pairs = [{"from": r.source, "to": r.target, "T": r.T, "rot_sigma": r.rotation_sigma, "trans_sigma": r.translation_sigma}
             for r in c.relative]
    return {"cameras": cams, "pairs": pairs, "raw": c.raw}


def relative(T_a, T_b):
    """T_a_b (maps points of frame b into frame a) from two T_platform_*."""
    return np.linalg.inv(T_a) @ T_b


def pose_error(T_est, T_true):
    """(rotation error vector rad, translation error m) of T_est against T_true, in T_true's frame."""
    dR = T_true[:3, :3].T @ T_est[:3, :3]
    return rotation_vector(dR), T_est[:3, 3] - T_true[:3, 3]


def compare(calib, truth, first=None):
    """Errors of every camera and of every pair (first camera -> other) against the truth."""
    out = {"cameras": {}, "pairs": []}
    names = [n for n in calib["cameras"] if n in truth["cameras"]]
    for n in names:
        e, t = calib["cameras"][n], truth["cameras"][n]
        rv, dt = pose_error(e["T"], t["T"])
        out["cameras"][n] = {
            "fx": e["fx"] - t["fx"], "fy": e["fy"] - t["fy"], "cx": e["cx"] - t["cx"], "cy": e["cy"] - t["cy"],
            "k1": e["dist"][0] - t["dist"][0], "k2": e["dist"][1] - t["dist"][1],
            "rot_arcsec": float(np.linalg.norm(rv)) / ARCSEC, "trans_mm": float(np.linalg.norm(dt)) * 1e3,
            "sigma": e.get("sigma", {})}
    if not names:
        return out
    a = first or names[0]
    for b in names:
        if b == a:
            continue
        T_est = relative(calib["cameras"][a]["T"], calib["cameras"][b]["T"])
        T_true = relative(truth["cameras"][a]["T"], truth["cameras"][b]["T"])
        rv = rotation_vector(T_true[:3, :3].T @ T_est[:3, :3])
        # Rotation error on the left (in a's frame), as the reported sigmas are.
        rv_left = rotation_vector(T_est[:3, :3] @ T_true[:3, :3].T)
        dt = T_est[:3, 3] - T_true[:3, 3]
        pair = {"from": a, "to": b, "rot_arcsec": float(np.linalg.norm(rv)) / ARCSEC,
                "trans_mm": float(np.linalg.norm(dt)) * 1e3, "rot_err": rv_left, "trans_err": dt}
        for p in calib.get("pairs", []):
            if p["from"] == a and p["to"] == b:
                pair["rot_sigma_arcsec"] = float(np.linalg.norm(p["rot_sigma"])) / ARCSEC
                pair["trans_sigma_mm"] = float(np.linalg.norm(p["trans_sigma"])) * 1e3
                with np.errstate(divide="ignore", invalid="ignore"):
                    pair["rot_z"] = np.abs(rv_left) / p["rot_sigma"]
                    pair["trans_z"] = np.abs(dt) / p["trans_sigma"]
        out["pairs"].append(pair)
    return out


def format_errors(err, label=""):
    lines = []
    for n, e in err["cameras"].items():
        s = e.get("sigma", {})
        lines.append("%s%s: fx %+.2f (σ %s) fy %+.2f cx %+.2f (σ %s) cy %+.2f (σ %s) px; mount %.1f arcsec %.2f mm"
                     % (label, n, e["fx"], "%.2f" % s["fx"] if "fx" in s else "-", e["fy"], e["cx"],
                        "%.2f" % s["cx"] if "cx" in s else "-", e["cy"], "%.2f" % s["cy"] if "cy" in s else "-",
                        e["rot_arcsec"], e["trans_mm"]))
    for p in err["pairs"]:
        lines.append("%s%s->%s: rotation %.1f arcsec (σ %s), translation %.3f mm (σ %s)"
                     % (label, p["from"], p["to"], p["rot_arcsec"],
                        "%.1f" % p["rot_sigma_arcsec"] if "rot_sigma_arcsec" in p else "-", p["trans_mm"],
                        "%.3f" % p["trans_sigma_mm"] if "trans_sigma_mm" in p else "-"))
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--calibration", required=True)
    ap.add_argument("--truth", required=True)
    args = ap.parse_args(argv)
    print(format_errors(compare(load_calibration(args.calibration), load_truth(args.truth))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
