"""The HTML report of a calibration result folder: DIR/report/index.html and its PNG figures.

    rosrun calibration_report calibration_report DIR [--output OUT] [--verdict-only]

Prints the path of index.html on stdout, then the one-sentence verdict (verdict.py) on stderr;
--verdict-only prints the verdict on stdout and writes nothing.

Reads only the result files (calibration.yaml, observations.yaml, residuals.yaml); writes nothing
outside the report folder.
"""
import argparse
import html
import math
import os
import sys
import time

import numpy as np
import turntable_calibration_py as tcp
from turntable_calibration_files.results import CalibrationFailed, FailedFolder, ResultFolder, ResultFolderError

from . import figures, geometry
from . import verdict as verdict_mod
from .geometry import rotation_angle, rotation_to_rpy

ARCSEC = math.pi / (180.0 * 3600.0)

# What each parameter is, in words.
DESCRIPTIONS = {
    "fx": "focal length along u", "fy": "focal length along v", "f": "focal length",
    "cx": "principal point u", "cy": "principal point v",
    "k1": "radial distortion r^2", "k2": "radial distortion r^4", "k3": "radial distortion r^6",
    "p1": "tangential distortion", "p2": "tangential distortion",
    "rx": "rotation vector x", "ry": "rotation vector y", "rz": "rotation vector z",
    "tx": "translation x", "ty": "translation y", "tz": "translation z",
    "non_orthogonality": "angle between the axes minus 90 degrees (rotation about Z)",
    "axis_offset": "distance between the two axes along Z",
    "outer_scale": "outer encoder scale error", "inner_scale": "inner encoder scale error",
}


def format_estimate(e):
    """(value text, sigma text) in the units a person reads: px, mm, degrees / arcsec."""
    if e.fixed:
        return ("%.6g" % e.value if e.value is not None else "-"), "held fixed"
    if not e.observable:
        return "not determined by the data", "-"
    s = e.sigma
    if e.unit == "m":
        return "%.3f mm" % (e.value * 1e3), ("%.3f mm" % (s * 1e3) if s is not None else "?")
    if e.unit == "rad":
        if abs(e.value) < 0.01:
            return "%.1f arcsec" % (e.value / ARCSEC), ("%.1f arcsec" % (s / ARCSEC) if s is not None else "?")
        return "%.4f deg" % math.degrees(e.value), ("%.1f arcsec" % (s / ARCSEC) if s is not None else "?")
    if e.unit == "px":
        return "%.3f px" % e.value, ("%.3f px" % s if s is not None else "?")
    return "%.6g" % e.value, ("%.2g" % s if s is not None else "?")


def k3_corner_shift_px(camera):
    """How far dropping k3 (Kalibr's radtan has none) moves the farthest image corner, px (the
    core's measure, the same as results_io's warning)."""
    return float(geometry.intrinsics(camera).k3CornerShiftPixels())


def radtan_costs(camera, observed_uv=None):
    """What Kalibr's radtan model (no k3) costs, px:
      drop_image / drop_observed: largest shift when k3 is simply dropped (camchain.yaml as written),
        over the whole image / over the detected corners;
      refit_image / refit_observed: largest error of the best radtan fit (k1, k2, p1, p2 refitted
        to the full model over the image, fx..cy kept), i.e. what a radtan calibration could reach;
      refit: the refitted [k1, k2, p1, p2]."""
    cam = geometry.intrinsics(camera)
    gu, gv = np.meshgrid(np.linspace(0, camera.width - 1, 41), np.linspace(0, camera.height - 1, 24))
    grid = np.stack([gu.ravel(), gv.ravel()], axis=1)
    rays, ok = cam.unproject(grid)
    rays, grid = rays[ok], grid[ok]

    def with_dist(dist):
        return tcp.CameraIntrinsics(width=cam.width, height=cam.height, fx=cam.fx, fy=cam.fy, cx=cam.cx,
                                    cy=cam.cy, dist=dist)

    def err(model, pts_rays, pts_uv):
        return np.linalg.norm(model.project(pts_rays)[0] - pts_uv, axis=1)

    no_k3 = with_dist(list(camera.dist[:4]) + [0.0])
    # The pixel is linear in (k1, k2, p1, p2): the core's Jacobian columns are the least-squares
    # design matrix, the pinhole pixel the offset.
    _, _, _, J_params = cam.projectJacobians(rays)
    names = tcp.parameterNames("plumb_bob")
    cols = [names.index(n) for n in ("k1", "k2", "p1", "p2")]
    A = J_params[:, :, cols].reshape(-1, 4)
    b = (grid - with_dist([0.0] * 5).project(rays)[0]).reshape(-1)
    k = np.linalg.lstsq(A, b, rcond=None)[0]
    refit = with_dist([k[0], k[1], k[2], k[3], 0.0])
    out = {"drop_image": float(err(no_k3, rays, grid).max()), "refit_image": float(err(refit, rays, grid).max()),
           "refit": [float(v) for v in k], "drop_observed": None, "refit_observed": None}
    if observed_uv is not None and len(observed_uv):
        orays, ook = cam.unproject(observed_uv)
        out["drop_observed"] = float(err(no_k3, orays[ook], observed_uv[ook]).max())
        out["refit_observed"] = float(err(refit, orays[ook], observed_uv[ook]).max())
    return out


def plain_warnings(result):
    """Everything a person should know before using the result, in plain words: the solver's own
    warnings, then checks of the report. Returns a list of (severity, text); severity is
    'warning' or 'note'."""
    out = [("warning", w) for w in result.warnings]
    if result.rank is not None and result.num_parameters is not None and result.rank < result.num_parameters:
        out.append(("warning", "Only %d of the %d unknowns are constrained by the data: %d combination(s) of "
                    "parameters could take any value without changing the fit. Parameters reported as not "
                    "determined have no value." % (result.rank, result.num_parameters,
                                                    result.num_parameters - result.rank)))
    for cam in result.cameras:
        for e in cam.intrinsics + cam.pose_parameters:
            if not e.observable:
                out.append(("warning", "%s: %s (%s) could not be determined from these views, so no value is given."
                            % (cam.name, e.name, DESCRIPTIONS.get(e.name, e.name))))
        for e in cam.intrinsics:
            if e.name in ("k2", "k3") and e.observable and not e.fixed and e.sigma is not None and e.sigma > abs(e.value):
                out.append(("note", "%s: %s = %.3g is not distinguishable from zero (1-sigma %.2g): the views do "
                            "not reach far enough into the image corners to pin the outer distortion down. It is "
                            "correlated with k1/k2, so the fit is still good where corners were seen." %
                            (cam.name, e.name, e.value, e.sigma)))
        shift = k3_corner_shift_px(cam)
        if shift > 0.1:
            c = radtan_costs(cam, figures.camera_uv(result, cam.name))
            seen = ("; within the detected corners up to %.2f px" % c["drop_observed"]
                    if c["drop_observed"] is not None else "")
            refit_seen = (" (%.2f px within the detected corners)" % c["refit_observed"]
                          if c["refit_observed"] is not None else "")
            out.append(("warning", "%s: Kalibr's camchain.yaml (radtan model) has no k3 (here %.4g), so it is "
                        "dropped there. That moves the image corners by %.1f px%s. A radtan model refitted to "
                        "this lens (k1..p2 = %s) would still be off by up to %.2f px over the image%s. Use "
                        "calibration.yaml or %s.yaml (full plumb_bob model) where the image edges matter."
                        % (cam.name, cam.dist[4], shift, seen, ", ".join("%.4g" % v for v in c["refit"]),
                           c["refit_image"], refit_seen, cam.name)))
        cov = figures.coverage_fraction(result, result.cameras.index(cam))
        if cov is not None and cov < 0.5:
            out.append(("warning", "%s: detected corners cover only %.0f %% of the image (coverage map). The "
                        "distortion outside the covered part is extrapolated; add views that bring the board "
                        "there." % (cam.name, 100 * cov)))
    for e in result.turntable:
        if e.observable and not e.fixed and e.sigma is not None and e.sigma > abs(e.value) / 2.0:
            v, s = format_estimate(e)
            out.append(("note", "Turntable %s (%s) is %s with a 1-sigma of %s: not significantly different from "
                        "zero with these data." % (e.name, DESCRIPTIONS.get(e.name, ""), v, s)))
        elif not e.observable:
            out.append(("warning", "Turntable %s could not be determined from these poses." % e.name))
    if result.num_outliers > 0:
        n_img = len({int(k) for k in result.corners[result.corners[:, 6] > 0.5, 0]}) if len(result.corners) else 0
        out.append(("note", "%d corner(s)%s were flagged as outliers (far from the fit, e.g. a mis-detection) and "
                    "left out of the final solve; they are marked red in the figures."
                    % (result.num_outliers, " in %d image(s)" % n_img if n_img else "")))
    bad_images = [im["image"] for im in result.images if im.get("outlier")]
    if bad_images:
        out.append(("warning", "%d image(s) fit much worse than the others: %s. Check them for motion blur, a "
                    "moved board or a wrong angle pairing." % (len(bad_images), ", ".join(bad_images[:10]) +
                                                                (" ..." if len(bad_images) > 10 else ""))))
    if math.isfinite(result.sigma0_px) and result.sigma0_px > 1.0:
        out.append(("warning", "The corner noise estimated from the fit is %.2f px, much more than a sharp "
                    "checkerboard gives (about 0.1-0.3 px): the model does not fit the data well." % result.sigma0_px))
    return out


def _table(header, rows, cls=""):
    h = "".join("<th>%s</th>" % html.escape(x) for x in header)
    body = "".join("<tr>%s</tr>" % "".join("<td>%s</td>" % html.escape(str(c)) for c in r) for r in rows)
    return '<table class="%s"><tr>%s</tr>%s</table>' % (cls, h, body)


def _estimate_rows(estimates):
    rows = []
    for e in estimates:
        v, s = format_estimate(e)
        rows.append([e.name, DESCRIPTIONS.get(e.name, ""), v, s])
    return rows


def _pose_summary(T):
    roll, pitch, yaw = rotation_to_rpy(T[:3, :3])
    t = T[:3, 3] * 1e3
    return ("(%.2f, %.2f, %.2f) mm" % tuple(t),
            "roll %.3f, pitch %.3f, yaw %.3f deg" % (math.degrees(roll), math.degrees(pitch), math.degrees(yaw)))


CSS = """
body { font-family: sans-serif; margin: 2em; max-width: 1250px; color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.8em 0; }
td, th { border: 1px solid #ccc; padding: 3px 8px; text-align: left; font-size: 0.92em; }
th { background: #f0f0f0; }
.warning { background: #fff3cd; border-left: 5px solid #e0a800; padding: 6px 10px; margin: 6px 0; }
.note { background: #eef5ff; border-left: 5px solid #6a9fd8; padding: 6px 10px; margin: 6px 0; }
.ok { background: #e8f6e8; border-left: 5px solid #3a3; padding: 6px 10px; margin: 6px 0; }
img { max-width: 100%; border: 1px solid #ddd; margin: 6px 0; }
.figs { display: flex; flex-wrap: wrap; gap: 10px; align-items: flex-start; }
"""


class Progress:
    """The figures' progress on stderr (turntable_calibration_py.progress): step, elapsed, time left."""

    def __init__(self, total, stream=None):
        from turntable_calibration_py.progress import ProgressLine
        self.total, self.done, self.t0 = total, 0, time.time()
        self.line = ProgressLine(stream or sys.stderr)

    def step(self, what):
        self.done += 1
        el = time.time() - self.t0
        left = el / self.done * (self.total - self.done)
        bar = "#" * int(20 * self.done / self.total)
        self.line.show(self.done, self.total, "report [%-20s] %d/%d %s, %.1f s elapsed, about %.0f s left"
                       % (bar, self.done, self.total, what, el, left), el)


def _head(title):
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>%s</title><style>%s</style>"
            "</head><body>" % (html.escape(title), CSS))


def _verdict_html(directory):
    v = verdict_mod.verdict(directory)
    return '<div class="%s"><b>Verdict:</b> %s</div>' % ("ok" if v.trusted else "warning", html.escape(v.reason))


def _files(directory):
    out = ["<h2>Files</h2><ul>"]
    for f in sorted(os.listdir(directory)):
        if os.path.isfile(os.path.join(directory, f)) and ".previous-" not in f:
            out.append('<li><a href="../%s">%s</a></li>' % (html.escape(f), html.escape(f)))
    out.append("</ul></body></html>")
    return "\n".join(out)


def _write(out_dir, parts):
    path = os.path.join(out_dir, "index.html")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(parts))
    os.replace(tmp, path)
    return path


def write_failure_report(folder, out_dir):
    """The report of a failed calibration: why, and what was observed (poses, coverage)."""
    parts = [_head("Calibration failed")]
    add = parts.append
    add("<h1>Turntable calibration: FAILED</h1>")
    add("<p>Result folder <code>%s</code>. The solver refused to give a result (%s), so there is no "
        "calibration.yaml. Below: why, and what the data cover.</p>"
        % (html.escape(folder.directory), html.escape(os.path.basename(folder.failure.path))))
    add(_verdict_html(folder.directory))
    add("<h2>Why</h2>")
    for e in folder.errors:
        add('<div class="warning"><b>Error:</b> %s</div>' % html.escape(e))
    for w in folder.warnings:
        add('<div class="note"><b>Solver note:</b> %s</div>' % html.escape(w))
    name = figures.turntable_poses(folder, out_dir)
    if name:
        add("<h2>Turntable poses</h2><img src=\"%s\" alt=\"turntable poses\">" % name)
    for i, cam in enumerate(folder.cameras):
        name = figures.coverage_map(folder, i, out_dir)
        if name:
            add("<h2>Camera %s</h2><img src=\"%s\" alt=\"coverage\">" % (html.escape(cam.name), name))
    if folder.rejected:
        add("<h2>Images not used</h2>")
        add(_table(["camera", "stamp", "reason"], [[r.get("camera", ""), r.get("stamp", ""), r.get("reason", "")]
                                                   for r in folder.rejected]))
    add(_files(folder.directory))
    return _write(out_dir, parts)


def write_report(directory, out_dir=None, predicted=None):
    """Writes the report; returns the path of index.html. Raises ResultFolderError (not for a failed
    calibration: that gets a report of its reasons and observations, and CalibrationFailed is
    not raised)."""
    from . import verification as verification_mod
    if not os.path.exists(os.path.join(directory, "calibration.yaml")) and \
            not os.path.exists(os.path.join(directory, "calibration_failed.yaml")) and \
            verification_mod.find_verification(directory):
        # A re-verification folder (calibrate_bag --verify): its verdicts only.
        out_dir = out_dir or os.path.join(os.path.abspath(directory), "report")
        os.makedirs(out_dir, exist_ok=True)
        return _write(out_dir, [_head("Re-verification report"), "<h1>Turntable calibration re-verification</h1>",
                                verification_mod.section_of(directory), _files(os.path.abspath(directory))])
    try:
        result = ResultFolder(directory)
    except CalibrationFailed as failure:
        folder = FailedFolder(directory, failure)
        out_dir = out_dir or os.path.join(folder.directory, "report")
        os.makedirs(out_dir, exist_ok=True)
        return write_failure_report(folder, out_dir)
    out_dir = out_dir or os.path.join(result.directory, "report")
    os.makedirs(out_dir, exist_ok=True)
    parts = [_head("Calibration report")]
    add = parts.append
    add("<h1>Turntable calibration report</h1>")
    add("<p>Result folder <code>%s</code>, solved %s.</p>" % (html.escape(result.directory), html.escape(result.created)))
    summary = [["cameras", ", ".join(c.name for c in result.cameras)],
               ["images", str(len(result.images) or sum(c.num_images for c in result.cameras))],
               ["reprojection RMS", "%.3f px" % result.rms_px],
               ["estimated corner noise (sigma0)", "%.3f px" % result.sigma0_px],
               ["unknowns constrained (rank)", "%s of %s" % (result.rank, result.num_parameters)],
               ["outlier corners", str(result.num_outliers)]]
    add(_table(["", ""], summary))
    add(_verdict_html(result.directory))

    add("<h2>Warnings</h2>")
    warns = plain_warnings(result)
    if not warns:
        add('<div class="ok">No warnings: every parameter is constrained by the data.</div>')
    for sev, text in warns:
        add('<div class="%s"><b>%s:</b> %s</div>' % (sev, "Warning" if sev == "warning" else "Note", html.escape(text)))

    progress = Progress(3 + 4 * len(result.cameras))
    add("<h2>The rig</h2>")
    name = figures.rig_sketch(result, out_dir)
    progress.step("rig sketch")
    add('<img src="%s" alt="3D sketch of the rig" width="900">' % name)
    name = figures.turntable_poses(result, out_dir)
    progress.step("turntable poses")
    if name:
        add('<img src="%s" alt="turntable poses">' % name)

    add("<h2>Per image</h2>")
    name = figures.image_rms_bars(result, out_dir)
    progress.step("RMS per image")
    add('<img src="%s" alt="RMS per image">' % name if name else "<p>No residuals.yaml: no per-image errors.</p>")

    for i, cam in enumerate(result.cameras):
        add("<h2>Camera %s</h2>" % html.escape(cam.name))
        add("<p>%d images, %d corners, RMS %.3f px, model %s, topic <code>%s</code>.</p>"
            % (cam.num_images, cam.num_corners, cam.rms_px, html.escape(cam.model), html.escape(cam.image_topic)))
        add('<div class="figs">')
        for fig in (figures.error_scatter, figures.residual_vectors, figures.coverage_map,
                    figures.projection_uncertainty_map):
            name = fig(result, i, out_dir)
            progress.step("%s %s" % (cam.name, fig.__name__.replace("_", " ")))
            if name:
                add('<img src="%s" alt="%s" %s>' % (name, name, 'width="520"' if fig is figures.error_scatter else ""))
        add("</div>")
        add("<h3>Intrinsics (1-sigma)</h3>")
        add(_table(["parameter", "meaning", "value", "1-sigma"], _estimate_rows(cam.intrinsics)))
        t, rpy = _pose_summary(cam.T_platform_camera)
        add("<h3>Pose on the platform, T_platform_camera (camera &rarr; platform)</h3>")
        add("<p>translation %s; rotation %s.</p>" % (t, rpy))
        add(_table(["parameter", "meaning", "value", "1-sigma"], _estimate_rows(cam.pose_parameters)))

    if result.relative:
        add("<h2>Camera to camera</h2>")
        rows = []
        for r in result.relative:
            t, rpy = _pose_summary(r.T)
            rows.append(["%s &rarr; %s" % (r.source, r.target), t,
                         "%.3f mm" % (1e3 * np.linalg.norm(r.T[:3, 3])),
                         "(%.3f, %.3f, %.3f) mm" % tuple(1e3 * r.translation_sigma),
                         "%.4f deg" % math.degrees(rotation_angle(r.T[:3, :3])), rpy,
                         "(%.1f, %.1f, %.1f) arcsec" % tuple(r.rotation_sigma / ARCSEC)])
        h = ["", "translation", "distance", "translation 1-sigma", "rotation angle", "rotation", "rotation 1-sigma"]
        table = _table(h, rows).replace("&amp;rarr;", "&rarr;")
        add(table)
        add("<p>T_from_to maps points from the second camera's optical frame into the first's.</p>")

    add("<h2>Turntable</h2>")
    add(_table(["parameter", "meaning", "value", "1-sigma"], _estimate_rows(result.turntable)))
    if result.boards:
        add("<h2>Boards</h2>")
        rows = []
        for b in result.boards:
            t, rpy = _pose_summary(b.T_base_board)
            rows.append([b.name, b.describe(),
                         b.num_images, t, rpy])
        add(_table(["board", "size", "images", "T_base_board translation", "rotation"], rows))

    from . import predicted as predicted_mod
    ppath = predicted_mod.find_predicted(result.directory, predicted)
    if ppath:
        try:
            add(predicted_mod.section(result, predicted_mod.load_predicted(ppath), ppath))
        except (OSError, ValueError, KeyError, TypeError) as e:
            add('<div class="warning"><b>Warning:</b> %s</div>' % html.escape("predicted sigmas not shown: %s" % e))

    add(verification_mod.section_of(result.directory))
    add(_files(result.directory))
    return _write(out_dir, parts)


def main(argv=None):
    p = argparse.ArgumentParser(prog="calibration_report",
                                description="Writes DIR/report/index.html and PNG figures from a calibration "
                                            "result folder (calibration.yaml, observations.yaml, residuals.yaml).")
    p.add_argument("directory", help="the result folder")
    p.add_argument("--output", help="report folder (default DIR/report)")
    p.add_argument("--predicted", help="predicted.yaml of the planned sweep (default DIR/predicted.yaml if "
                                       "present): shown against the obtained sigmas")
    p.add_argument("--verdict-only", action="store_true",
                   help="print only the one-sentence verdict (on stdout) and write nothing")
    a = p.parse_args(argv)
    try:
        if a.verdict_only:
            print(verdict_mod.verdict(a.directory).line())
            return 0
        path = write_report(a.directory, a.output, a.predicted)
        line = verdict_mod.verdict(a.directory).line(path)
    except ResultFolderError as e:
        print("calibration_report: %s" % e, file=sys.stderr)
        return 1
    if os.path.exists(os.path.join(a.directory, "calibration_failed.yaml")) and \
            not os.path.exists(os.path.join(a.directory, "calibration.yaml")):
        print("calibration_report: the calibration failed; the report says why", file=sys.stderr)
    print(path, flush=True)
    print(line, file=sys.stderr, flush=True)
    return 0
