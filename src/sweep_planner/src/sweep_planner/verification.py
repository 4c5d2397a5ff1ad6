"""The re-verification plan (issue 17): a few poses per camera that make the test "has this camera
moved since the calibration?" most sensitive, with the minimum detectable change printed before
the first move.

    plan_verification(rig, calibration_path, ...)   -> VerificationPlan (plan, figures, words)
    format_verification(vp)                          the lines `sequencer --plan verify` prints

The choice and the figures come from the C++ predictor (turntable_calibration_prediction's planVerification, in-process
through the binding turntable_calibration_py.predictUncertainty, mode "verify"), which runs the
calibration core's verification covariance (turntable_calibration_core/verification.h) on the exact
corners of the candidate poses with the CALIBRATED cameras of calibration.yaml (the stored model a
verification holds) and the nominal board pose of the rig description. The candidates are the
lattice poses of the rig description (step, soft limits, whole board inside the image).
"""

from .accuracy import DEFAULT_CORNER_SIGMA_PX, _flat, candidates, plan_from_poses, rig_request, run_predictor
from .budget import move_seconds
from .planning import PlanningError

DEFAULT_TARGET_ROTATION_ARCSEC = 20.0
DEFAULT_TARGET_TRANSLATION_MM = 0.1
DEFAULT_FALSE_ALARM_RATE = 0.01
DEFAULT_DETECTION_PROBABILITY = 0.95
# Turntable time model of the estimate (config/turntable.yaml's defaults): trapezoidal moves per
# axis, then the settling and the exposure.
MAX_VELOCITY_DEG_S = 10.0
ACCELERATION_DEG_S2 = 20.0
PER_POSE_S = 1.0


def turntable_seconds(angles, start=(0.0, 0.0), per_pose=PER_POSE_S):
    """Estimated turntable time of visiting `angles` [(outer, inner)] in order from `start` and back:
    both axes move together (the slower one counts), then per_pose seconds to settle and expose."""
    t, here = 0.0, start
    for (b, a) in list(angles) + [start]:
        t += max(move_seconds(b - here[0], MAX_VELOCITY_DEG_S, ACCELERATION_DEG_S2),
                 move_seconds(a - here[1], MAX_VELOCITY_DEG_S, ACCELERATION_DEG_S2))
        here = (b, a)
    return t + per_pose * len(angles)


def calibrated_rig_request(rig, calibration, corner_sigma_px, cameras):
    """The predictor's rig: the calibrated cameras (intrinsics, distortion, mounts) and turntable
    error model of `calibration` (turntable_calibration_files.CalibrationFile), the nominal board
    pose(s). Refuses a calibration of other cameras or another image size, naming them."""
    req = rig_request(rig, corner_sigma_px, cameras)
    by_name = {c.name: c for c in calibration.cameras}
    missing = [n for n in cameras if n not in by_name]
    if missing:
        raise PlanningError("%s calibrates the cameras %s, not %s of the rig description %s; verify with the "
                            "calibration of this rig" % (calibration.path, ", ".join(sorted(by_name)),
                                                         ", ".join(missing), rig.source))
    for cam in req["cameras"]:
        c = by_name[cam["name"]]
        if (c.width, c.height) != (cam["width"], cam["height"]):
            raise PlanningError("%s: %s was calibrated on %dx%d images; the rig description %s says %dx%d"
                                % (calibration.path, c.name, c.width, c.height, rig.source, cam["width"],
                                   cam["height"]))
        cam.update({"fx": float(c.fx), "fy": float(c.fy), "cx": float(c.K[0, 2]), "cy": float(c.K[1, 2]),
                    "distortion": [float(x) for x in c.dist], "T_platform_camera": _flat(c.T_platform_camera)})
    for board in calibration.boards or []:
        if (board.cols, board.rows) != (rig.corners_cols, rig.corners_rows) or \
                abs(board.square_size - rig.square_size) > 1e-9 * rig.square_size:
            raise PlanningError("%s was calibrated with a %dx%d board of %.6g mm squares; the rig description %s "
                                "has %dx%d of %.6g mm: verify with the calibration's board"
                                % (calibration.path, board.cols, board.rows, board.square_size * 1e3, rig.source,
                                   rig.corners_cols, rig.corners_rows, rig.square_size * 1e3))
    req["turntable"].update({k: float(calibration.turntable_value(k, 0.0))
                             for k in ("non_orthogonality", "axis_offset", "outer_scale", "inner_scale")})
    return req


class VerificationPlan:
    """The plan, the predictor's answer (per camera poses, mdc_rotation_arcsec, mdc_translation_mm),
    the estimated turntable time and the words."""

    def __init__(self, plan, answer, seconds, messages, targets, false_alarm_rate, detection_probability):
        self.plan, self.answer, self.seconds, self.messages = plan, answer, seconds, messages
        self.targets, self.false_alarm_rate, self.detection_probability = targets, false_alarm_rate, \
            detection_probability


def plan_verification(rig, calibration_path, corner_sigma_px=DEFAULT_CORNER_SIGMA_PX,
                      false_alarm_rate=DEFAULT_FALSE_ALARM_RATE, detection_probability=DEFAULT_DETECTION_PROBABILITY,
                      target_rotation_arcsec=DEFAULT_TARGET_ROTATION_ARCSEC,
                      target_translation_mm=DEFAULT_TARGET_TRANSLATION_MM, cameras=None, max_poses_per_camera=8):
    """The verification plan for `calibration_path` (a calibration.yaml). Raises PlanningError for
    a calibration that does not belong to the rig, or when no camera can be verified."""
    from turntable_calibration_files import ResultFolderError, load_calibration
    try:
        cal = load_calibration(calibration_path)
    except ResultFolderError as e:
        raise PlanningError("verify plan: %s" % e)
    cal.path = calibration_path
    cams = list(rig.cameras) if cameras is None else list(cameras)
    cand = candidates(rig, cams)
    if not cand:
        raise PlanningError("verify plan: no lattice pose shows a camera the whole board within the soft limits")
    req = {"mode": "verify", "rig": calibrated_rig_request(rig, cal, corner_sigma_px, cams),
           "poses": [{"camera": c, "placement": pn, "outer": b, "inner": a} for (pn, c, _, _, b, a) in cand],
           "verify": {"false_alarm_rate": false_alarm_rate, "detection_probability": detection_probability,
                      "target_rotation_arcsec": target_rotation_arcsec, "target_translation_mm": target_translation_mm,
                      "max_poses_per_camera": int(max_poses_per_camera)}}
    if cal.covariance_parameters:  # the calibration's own uncertainty enters the test and the MDC
        req["verify"]["model_covariance"] = {"parameters": list(cal.covariance_parameters),
                                             "matrix": [float(x) for x in cal.covariance.ravel()]}
    ans = run_predictor(req)
    if not ans["chosen"]:
        raise PlanningError("verify plan: no camera can be verified: %s" % "; ".join(ans.get("notes") or []))
    plan = plan_from_poses(rig, "verify", [cand[k] for k in ans["chosen"]])
    seconds = turntable_seconds([(p.outer, p.inner) for p in plan.poses()])
    return VerificationPlan(plan, ans, seconds, list(ans.get("notes") or []),
                            (target_rotation_arcsec, target_translation_mm), false_alarm_rate, detection_probability)


def format_verification(vp):
    """The lines printed before the verification starts."""
    lines = ["verification plan: %d poses, about %.0f s of turntable time (moves at %.0f deg/s, %.1f s per pose to "
             "settle and expose)" % (len(vp.plan.poses()), vp.seconds, MAX_VELOCITY_DEG_S, PER_POSE_S),
             "minimum detectable change (flagged with probability %.0f %% at a false-alarm rate of %.2g %%; "
             "targets %.3g arcsec, %.3g mm):" % (100 * vp.detection_probability, 100 * vp.false_alarm_rate,
                                                 vp.targets[0], vp.targets[1])]
    for c in vp.answer["cameras"]:
        r, t = c["mdc_rotation_arcsec"], c["mdc_translation_mm"]
        lines.append("  %-8s %2d poses  rotation %s  shift %s" % (
            c["name"], c["poses"], "%.1f arcsec" % r if r is not None else "not constrained",
            "%.4f mm" % t if t is not None else "not constrained"))
    lines.append("targets %s" % ("met" if vp.answer["target_met"] else "NOT met"))
    lines += vp.messages
    return "\n".join(lines)
