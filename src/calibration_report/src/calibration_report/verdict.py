"""The one-sentence verdict on a result folder: can the calibration be trusted and, if not, the one
thing to do about it. Computed here only, from what the result already carries (the refusal's
reasons, the rank and the unconstrained parameters, the corner noise, the images flagged as fitting
badly, and how far from the principal point the detected corners reach); printed by
calibration_report (and through it by calibrate_bag) and by the main job (scripts/sim_rig.py),
shown at the top of the report.

ROS-free and without matplotlib (calibrate_bag --no-report runs `calibration_report DIR
--verdict-only`).
"""
import math
import os
import re

import numpy as np
from turntable_calibration_files import CalibrationFailed, FailedFolder, ResultFolder, read_verification

# The lens model counts as constrained up to the radius (from the principal point) that the detected
# corners reach; beyond it the distortion polynomial is extrapolated. The verdict asks them to reach
# this share of the radius of the farthest image corner. Measured on the default sim world with
# calibrate_bag (make_sim_bag bags): the paper plan reaches 0.43 (cam1) and 0.47 (cam0) of it, and
# its lens model is 126-144 px off at the image corners; the coverage plan reaches 0.81 and 0.83
# (the board's inner corners cannot reach the image corner), and is 0.1-0.4 px off there (README
# "What the plans give").
LENS_REACH = 0.75
# Above this estimated corner noise the model does not fit the data (a sharp board gives 0.1-0.3 px).
MAX_SIGMA0_PX = 1.0

NEAR_OR_COVERAGE = "add a near placement or run the coverage plan (sequencer --plan coverage)"
_ADVICE = re.compile(r"(?:^|(?<=[.;:] ))((?:Add|Use|Run|Move|Check|Turn|Bring|Place)\b[^.;]*)")


class Verdict:
    """trusted: bool; reason: the sentence without the pointer to the report."""

    def __init__(self, trusted, reason):
        self.trusted, self.reason = trusted, reason

    def line(self, report=None):
        """The printed line: 'VERDICT: <reason>; report: <path>' (the path when there is one)."""
        return "VERDICT: %s%s" % (self.reason, "; report: %s" % report if report else "")


def _advice(texts, default):
    """The first imperative sentence ("Add poses that turn both axes") of the solver's texts."""
    for t in texts:
        m = _ADVICE.search(t)
        if m:
            s = m.group(1).strip()
            return s[0].lower() + s[1:]
    return default


def lens_reach(folder):
    """{camera: (radius reached by the detected corners, radius of the farthest image corner)} in
    px from the principal point (the estimated one; the image centre for a refused calibration)."""
    out = {}
    for cam in folder.cameras:
        if getattr(cam, "K", None) is not None:
            cx, cy = float(cam.K[0, 2]), float(cam.K[1, 2])
        else:
            cx, cy = (cam.width - 1) / 2.0, (cam.height - 1) / 2.0
        corners = np.array([[0, 0], [cam.width - 1, 0], [0, cam.height - 1], [cam.width - 1, cam.height - 1]], float)
        image = float(np.max(np.hypot(corners[:, 0] - cx, corners[:, 1] - cy)))
        uv = [o["corners"] for o in folder.observations if o["camera"] == cam.name and len(o["corners"])]
        reached = float(np.max(np.hypot(*(np.vstack(uv) - [cx, cy]).T))) if uv else 0.0
        out[cam.name] = (reached, image)
    return out


def _misfit(fit):
    """(what, to do) of a fit check that failed, or None."""
    if fit is None or fit.passed:
        return None
    return fit.sentence().rstrip(". "), fit.advice or "check the images, the pairing and the lens model"


def _repeated(fit):
    """'; ...' naming the cameras whose images repeat each other's errors (the fit check's test 5:
    their sigmas count them as the fewer independent images they are worth), or ''."""
    rep = fit.repeated() if fit is not None else []
    if not rep:
        return ""
    return "; the images of %s repeat each other's errors, and their sigmas count them as %s independent ones" % (
        ", ".join(n for n, _, _ in rep),
        ", ".join("%d of %d" % (round(k / f), k) for _, k, f in rep))


def _refused(folder):
    misfit = _misfit(getattr(folder, "fit_check", None))
    if misfit:
        # The fit comes first: a misfit is never followed by advice about the image edges.
        return Verdict(False, "REFUSED, no calibration was written: the fit fails: %s; to do: %s, then calibrate "
                       "again" % misfit)
    first = folder.errors[0] if folder.errors else "the solver gave no reason"
    first = first.rstrip(". ")
    return Verdict(False, "REFUSED, no calibration was written: %s; to do: %s, then calibrate again"
                   % (first, _advice(folder.errors + folder.warnings,
                                     "add poses that turn both axes and bring the board into every part of "
                                     "each image (the coverage plan)")))


def _verification_verdict(path):
    """The Verdict of a re-verification folder (calibrate_bag --verify: verification.yaml only)."""
    v = read_verification(path)
    changed = [c.name for c in v.cameras if c.changed]
    if changed:
        return Verdict(False, "NOT TRUSTED: %s changed since %s; to do: calibrate again before measuring"
                       % (", ".join(changed), v.calibration))
    undecided = [c.name for c in v.cameras if c.verdict == "no_verdict"]
    misfit = _misfit(getattr(v, "fit_check", None))
    if undecided and misfit:
        return Verdict(False, "NOT VERIFIED: no verdict for %s: the verification images do not fit the stored "
                       "calibration: %s; to do: %s" % ((", ".join(undecided),) + misfit))
    if undecided:
        return Verdict(False, "NOT VERIFIED: no verdict for %s (see the report); to do: run the verification "
                       "plan again (sequencer --plan verify --calibration %s)" % (", ".join(undecided), v.calibration))
    return Verdict(True, "TRUSTED: every verified camera is unchanged since %s" % v.calibration)


def verdict(directory):
    """The Verdict of a result folder (calibration.yaml, or calibration_failed.yaml, or a
    re-verification folder holding only verification.yaml). Raises
    turntable_calibration_files.ResultFolderError for a folder that is none of them."""
    if not os.path.exists(os.path.join(directory, "calibration.yaml")) and \
            not os.path.exists(os.path.join(directory, "calibration_failed.yaml")) and \
            os.path.exists(os.path.join(directory, "verification.yaml")):
        return _verification_verdict(os.path.join(directory, "verification.yaml"))
    try:
        result = ResultFolder(directory, residual_corners=False)  # the images' flags suffice
    except CalibrationFailed as failure:
        return _refused(FailedFolder(directory, failure))
    misfit = _misfit(result.fit_check)
    if misfit:
        return Verdict(False, "NOT TRUSTED: the fit fails (written only because solver.accept_misfit is set): %s; "
                       "to do: %s" % misfit)
    free = [e.name for c in result.cameras for e in c.intrinsics + c.pose_parameters
            if not e.observable and not e.fixed]
    free += ["turntable %s" % e.name for e in result.turntable if not e.observable and not e.fixed]
    if free or (result.rank is not None and result.num_parameters is not None
                and result.rank < result.num_parameters):
        what = ", ".join(free) if free else "%d combination(s) of the unknowns" % (result.num_parameters - result.rank)
        return Verdict(False, "NOT TRUSTED: the data do not constrain %s; to do: %s" % (what, _advice(
            result.warnings, "add poses that turn both axes (or a second board placement) and calibrate again")))
    if math.isfinite(result.sigma0_px) and result.sigma0_px > MAX_SIGMA0_PX:
        return Verdict(False, "NOT TRUSTED: the model does not fit the data (corner noise %.2f px, a sharp board "
                       "gives 0.1-0.3 px); to do: check the images for motion blur, a moved board or a wrong "
                       "angle pairing" % result.sigma0_px)
    bad = [im["image"] for im in result.images if im.get("outlier")]
    if bad:
        return Verdict(False, "NOT TRUSTED until checked: %d image(s) fit much worse than the others (%s); to do: "
                       "check them for motion blur, a moved board or a wrong angle pairing"
                       % (len(bad), ", ".join(bad[:3]) + (" ..." if len(bad) > 3 else "")))
    reach = lens_reach(result)
    short = [(n, r, img) for n, (r, img) in sorted(reach.items()) if r < LENS_REACH * img]
    repeated = _repeated(result.fit_check)
    if short:
        where = ", ".join("%s beyond %.0f px" % (n, r) for n, r, _ in short)
        return Verdict(False, "NOT TRUSTED near the image edges: the lens model is not constrained %s from the "
                       "centre (the image corners are %.0f px out); to do: %s%s"
                       % (where, max(img for _, _, img in short), NEAR_OR_COVERAGE, repeated))
    return Verdict(True, "TRUSTED: every parameter is constrained by the data and the detected corners reach at "
                   "least %d %% of the way to the image corners in every camera (reprojection RMS %.3f px, "
                   "corner noise %.3f px)%s" % (round(100 * LENS_REACH), result.rms_px, result.sigma0_px, repeated))

