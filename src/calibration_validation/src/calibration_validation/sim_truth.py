"""A calibration against the sim truth: the one comparison (issue 30).

    load_truth(path)              the sim truth of `make_sim_bag --truth FILE`
    truth_from_world(path)        the truth of a sim world file (config/sim_world*.yaml) and its document
    load_calibration(path)        calibration.yaml in the form compare() takes
    compare(calib, truth)         errors of every camera and of every pair (first camera -> other)
    format_errors(err)            compare()'s result as text
    model_error_px(cam, truth)    the lens model's error over the image (estimated against true rays)
    projection_grid_within(...)   the truth against calibration.yaml's projection-uncertainty grid
    report(calibration, world)    the main job's printout (intrinsics, lens, camera-to-camera) and its pairs

Both truth readers give {"cameras": {name: {fx, fy, cx, cy, dist, distortion_model, T, width,
height}}, "turntable": {...}, "board": {...}}; T is T_platform_camera (4x4). Camera models and poses
go through the core's binding (turntable_calibration_py); files are read by turntable_calibration_files.
Used by the main job (scripts/sim_rig.py), the studies in bench/ and the tests.
"""
import math

import numpy as np
import turntable_calibration_files
import turntable_calibration_py as tcp
import yaml

ARCSEC = math.pi / (180.0 * 3600.0)

# The distortion coefficients' names per lens model (camera_info's D order).
COEFFICIENTS = {"plumb_bob": ("k1", "k2", "p1", "p2", "k3"),
                "rational_polynomial": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
                "equidistant": ("k1", "k2", "k3", "k4")}


def rotation_vector(R):
    """Axis-angle vector of a rotation matrix, rad (the core's rotationVector)."""
    return tcp.rotationVector(np.asarray(R, dtype=float))


def _camera_dict(cam):
    return {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy, "dist": [float(x) for x in cam.dist],
            "distortion_model": cam.distortion_model, "T": np.asarray(cam.T_platform_camera, dtype=float),
            "width": cam.width, "height": cam.height}


def load_truth(path):
    """The sim truth written by `make_sim_bag --truth FILE` (read by turntable_calibration_files)."""
    t = turntable_calibration_files.load_truth(path)
    return {"cameras": {c.name: _camera_dict(c) for c in t.cameras}, "turntable": t.turntable, "board": t.board}


def truth_from_world(path):
    """(truth, world document) of a sim world file: its cameras' true intrinsics, lens and mounts
    (T_platform_camera from translation and rpy_deg, as rig_sim reads them)."""
    with open(path) as f:
        w = yaml.safe_load(f)
    cams = {}
    for c in w["cameras"]:
        roll, pitch, yaw = [math.radians(a) for a in c["T_platform_camera"]["rpy_deg"]]
        cams[c["name"]] = {"fx": c["fx"], "fy": c["fy"], "cx": c["cx"], "cy": c["cy"],
                           "dist": [float(x) for x in c["distortion"]],
                           "distortion_model": c.get("distortion_model", "plumb_bob"),
                           "T": np.asarray(tcp.poseFromRpy(c["T_platform_camera"]["translation"], roll, pitch, yaw)),
                           "width": c.get("width"), "height": c.get("height")}
    return {"cameras": cams, "turntable": w.get("turntable", {}) or {}, "board": w.get("board", {}) or {}}, w


def load_calibration(path):
    """calibration.yaml -> {cameras: {name: {fx, fy, cx, cy, dist, distortion_model, T, sigma: {...}}},
    pairs: [...], raw} (read by turntable_calibration_files: a camera it cannot use is an error, never
    dropped)."""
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
    pairs = [{"from": r.source, "to": r.target, "T": r.T, "rot_sigma": r.rotation_sigma,
              "trans_sigma": r.translation_sigma} for r in c.relative]
    return {"cameras": cams, "pairs": pairs, "raw": c.raw}


def relative(T_a, T_b):
    """T_a_b (maps points of frame b into frame a) from two T_platform_*."""
    return np.linalg.inv(T_a) @ T_b


def pose_error(T_est, T_true):
    """(rotation error vector rad, translation error m) of T_est against T_true, in T_true's frame."""
    return rotation_vector(T_true[:3, :3].T @ T_est[:3, :3]), T_est[:3, 3] - T_true[:3, 3]


def compare(calib, truth, first=None):
    """Errors of every camera and of every pair (first camera -> other) against the truth. A pair's
    rot_err is on the left (in the first camera's frame, as the reported sigmas are), trans_err the
    translation's; rot_sigma / trans_sigma the reported 1-sigma vectors (rad, m) when the file has the
    pair; T_est / T_true the two camera-to-camera transforms."""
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
        rv_left = rotation_vector(T_est[:3, :3] @ T_true[:3, :3].T)
        dt = T_est[:3, 3] - T_true[:3, 3]
        pair = {"from": a, "to": b, "rot_arcsec": float(np.linalg.norm(rv)) / ARCSEC,
                "trans_mm": float(np.linalg.norm(dt)) * 1e3, "rot_err": rv_left, "trans_err": dt,
                "T_est": T_est, "T_true": T_true}
        for p in calib.get("pairs", []):
            if p["from"] == a and p["to"] == b:
                pair["rot_sigma"] = np.asarray(p["rot_sigma"], dtype=float)
                pair["trans_sigma"] = np.asarray(p["trans_sigma"], dtype=float)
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


def _intrinsics(width, height, fx, fy, cx, cy, dist, model):
    return tcp.CameraIntrinsics(width=width, height=height, fx=fx, fy=fy, cx=cx, cy=cy, dist=dist,
                                distortion_model=model)


def _estimated_intrinsics(cal_cam):
    """calibration.yaml's camera mapping as the binding's CameraIntrinsics."""
    K = cal_cam["camera_matrix"]
    return _intrinsics(cal_cam["image_width"], cal_cam["image_height"], K[0], K[4], K[2], K[5],
                       cal_cam["distortion_coefficients"], cal_cam.get("distortion_model", "plumb_bob"))


def model_error_px(cal_cam, t):
    """Pixel distance between where the estimated and the true lens model put the same ray, for rays
    through the true image's pixels on a 16-px grid over the whole frame, its corners, edge midpoints
    and central region (the camera pose cancels: the intrinsics alone are compared). cal_cam: a camera
    mapping of calibration.yaml; t: a truth camera."""
    W, H = cal_cam["image_width"], cal_cam["image_height"]
    pts = {"frame": [(u, v) for v in np.arange(0.0, H, 16.0) for u in np.arange(0.0, W, 16.0)],
           "corners": [(0, 0), (W - 1, 0), (0, H - 1), (W - 1, H - 1)],
           "edges": [(W / 2, 0), (W / 2, H - 1), (0, H / 2), (W - 1, H / 2)],
           "centre": [(W / 2 + dx, H / 2 + dy) for dx in (-W / 6, W / 6) for dy in (-H / 6, H / 6)]}
    est = _estimated_intrinsics(cal_cam)
    true = _intrinsics(W, H, t["fx"], t["fy"], t["cx"], t["cy"], t["dist"], t.get("distortion_model", "plumb_bob"))
    out = {}
    for key, pp in pts.items():
        uv = np.array(pp, dtype=float)
        rays, _ = true.unproject(uv)
        est_uv, _ = est.project(rays)
        out[key] = [float(e) for e in np.linalg.norm(est_uv - uv, axis=1)]
    return out


def projection_grid_within(cal_cam, t, turntable, world_turntable, k=3.0):
    """The truth against the projection-uncertainty grid of calibration.yaml (issue 16): each grid
    point is held in turntable_base at the zero pose, at distance_m along the estimated ray of its
    pixel (as the grid defines it), projected through the true camera, its true mount and the true
    turntable model. cal_cam: calibration.yaml's camera; t: the truth camera; turntable:
    calibration.yaml's turntable; world_turntable: the sim world's. Returns (within k sigma, grid points)."""
    pu = cal_cam.get("projection_uncertainty")
    if not pu:
        return 0, 0
    W, H = cal_cam["image_width"], cal_cam["image_height"]
    est = _estimated_intrinsics(cal_cam)
    true = _intrinsics(W, H, t["fx"], t["fy"], t["cx"], t["cy"], t["dist"], t.get("distortion_model", "plumb_bob"))
    em = tcp.TurntableErrorModel()
    em.non_orthogonality = turntable["non_orthogonality"]["value"]
    em.axis_offset = turntable["axis_offset"]["value"]
    tm = tcp.TurntableErrorModel()
    tm.non_orthogonality = world_turntable.get("non_orthogonality_arcsec", 0.0) * ARCSEC
    tm.axis_offset = world_turntable.get("axis_offset_mm", 0.0) * 1e-3
    T_B_C = np.asarray(tcp.platformPose(0.0, 0.0, em)) @ np.asarray(cal_cam["T_platform_camera"]).reshape(4, 4)
    T_C_B_true = tcp.inversePose(np.asarray(tcp.platformPose(0.0, 0.0, tm)) @ np.asarray(t["T"]))
    uv = np.array([(u, v) for v in pu["v"] for u in pu["u"]], dtype=float)
    sig = np.array(pu["sigma_px"], dtype=float).reshape(-1)
    rays, _ = est.unproject(uv)
    rays = np.asarray(rays, dtype=float)
    X_B = tcp.transformPoints(T_B_C, pu["distance_m"] * rays / np.linalg.norm(rays, axis=1)[:, None])
    truth_uv, ok = true.project(tcp.transformPoints(T_C_B_true, X_B))
    d = np.linalg.norm(np.asarray(truth_uv) - uv, axis=1)
    within = np.asarray(ok, dtype=bool) & np.isfinite(sig) & (d < k * sig)
    return int(within.sum()), int(len(uv))


def _euler_zyx_deg(R):
    """Yaw, pitch, roll (deg) of R = Rz(yaw) Ry(pitch) Rx(roll) (the core's rpyFromRotation)."""
    roll, pitch, yaw = tcp.rpyFromRotation(R)
    return [math.degrees(yaw), math.degrees(pitch), math.degrees(roll)]


def report(calib_path, world_path, tf_T=None):
    """The main job's printout of a calibration against the sim world's truth: per camera the
    intrinsics and the lens model's error, per pair (cam0 -> other) the camera-to-camera transform,
    each beside its truth, error and reported 1-sigma; tf_T (the tf lookup of the first pair, 4x4)
    against calibration.yaml. Returns (text, pairs), pairs = [(from, to, T_est, rotation error,
    translation error, rotation 1-sigma, translation 1-sigma)] (rad, m; error on the left, in from's frame)."""
    calib = load_calibration(calib_path)  # every camera, or an error
    cal = calib["raw"]
    truth, _ = truth_from_world(world_path)
    err = compare(calib, truth, calib["pairs"][0]["from"] if calib["pairs"] else None)
    lines = ["\n=== Intrinsics: estimate vs sim truth ===",
             "%-5s %-4s %14s %14s %11s %10s %7s" % ("cam", "par", "estimate", "truth", "error", "1-sigma", "err/sig")]
    names = [n for n in sorted(cal["cameras"]) if n in truth["cameras"]]
    for n in names:
        c, t = cal["cameras"][n], truth["cameras"][n]
        K, D = c["camera_matrix"], c["distortion_coefficients"]
        est = {"fx": K[0], "fy": K[4], "cx": K[2], "cy": K[5]}
        tru = {"fx": t["fx"], "fy": t["fy"], "cx": t["cx"], "cy": t["cy"]}
        model = c.get("distortion_model", "plumb_bob")
        if model == t["distortion_model"]:
            for i, p in enumerate(COEFFICIENTS.get(model, ())):
                est[p], tru[p] = D[i], t["dist"][i]
        for p in est:
            sig = (c.get("intrinsics", {}) or {}).get(p, {}).get("sigma", float("nan"))
            e = est[p] - tru[p]
            lines.append("%-5s %-4s %14.6f %14.6f %+11.6f %10.6f %7.2f" % (
                n, p, est[p], tru[p], e, sig, e / sig if sig and sig == sig else float("nan")))
    lines.append("\n=== Lens model error over the frame, at the image corners and edges (estimate vs truth, px) ===")
    for n in names:
        c = cal["cameras"][n]
        e = model_error_px(c, truth["cameras"][n])
        k3 = (c.get("intrinsics", {}) or {}).get("k3", {}) or {}
        lines.append("%-5s over the frame (16-px grid): RMS %.3f px, max %.3f px; k3 %s"
                     % (n, float(np.sqrt(np.mean(np.square(e["frame"])))), max(e["frame"]),
                        "HELD at %g" % k3.get("value", 0.0) if k3.get("fixed") else "free"))
        lines.append("%-5s corners: max %.3f px, mean %.3f px; edge midpoints: max %.3f px; centre region: max %.3f px"
                     % (n, max(e["corners"]), np.mean(e["corners"]), max(e["edges"]), max(e["centre"])))
    lines.append("\n=== Camera-to-camera extrinsics (T_cam0_camN): estimate vs sim truth ===")
    results = []
    for p in err["pairs"]:
        if "rot_sigma" not in p:
            continue
        a, b, T_est, T_true = p["from"], p["to"], p["T_est"], p["T_true"]
        dR, dt, rs, ts = p["rot_err"], p["trans_err"], p["rot_sigma"], p["trans_sigma"]
        ye, yt = _euler_zyx_deg(T_est[:3, :3]), _euler_zyx_deg(T_true[:3, :3])
        lines.append("%s -> %s" % (a, b))
        lines.append("  %-12s %14s %14s %12s %10s" % ("", "estimate", "truth", "error", "1-sigma"))
        for i, nm in enumerate(["yaw (deg)", "pitch (deg)", "roll (deg)"]):
            lines.append("  %-12s %14.6f %14.6f %+9.2f\"" % (nm, ye[i], yt[i], (ye[i] - yt[i]) * 3600))
        for i, ax in enumerate("xyz"):
            lines.append("  %-12s %14.4f %14.4f %+9.4f mm %7.4f mm" % ("t%s (mm)" % ax, T_est[i, 3] * 1e3,
                                                                     T_true[i, 3] * 1e3, dt[i] * 1e3, ts[i] * 1e3))
        lines.append("  rotation error %.2f arcsec (1-sigma %.2f arcsec), translation error %.4f mm (1-sigma %.4f mm)"
                     % (np.linalg.norm(dR) / ARCSEC, np.linalg.norm(rs) / ARCSEC, np.linalg.norm(dt) * 1e3,
                        np.linalg.norm(ts) * 1e3))
        lines.append("  per axis error/sigma: rotation %s, translation %s" % (
            np.array2string(dR / rs, precision=2), np.array2string(dt / ts, precision=2)))
        results.append((a, b, T_est, dR, dt, rs, ts))
    lines.append("\nreprojection RMS %.4f px (sigma0 %.4f px), %d observations" % (
        cal.get("rms_px", float("nan")), cal.get("sigma0_px", float("nan")), cal.get("num_observations", 0)))
    for w in cal.get("warnings", []) or []:
        lines.append("WARNING: " + w)
    if tf_T is not None and results:
        lines.append("tf lookup %s -> %s matches calibration.yaml: max element difference %.2e" % (
            results[0][0], results[0][1], np.abs(tf_T - results[0][2]).max()))
    return "\n".join(lines), results
