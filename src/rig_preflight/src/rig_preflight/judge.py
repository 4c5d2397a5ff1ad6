"""The preflight's judgement: each measurement (preflight_measured.yaml, turntable_calibration's
preflight_bag) against what the configuration assumes, a verdict per finding (go / fix this first /
note) with the one thing to do, and the configuration values a sweep should run with.

No ROS here: plain data in, plain data out (unit-tested).

Rules (each finding's `todo` says them in words):
- encoder noise: the pairing's angle sigma and its standstill band rest on
  pairing.encoder_noise_arcsec; measured more than 1.3x off (either way) is proposed. Correlated
  noise (a window's mean keeps more than white noise would) is proposed as
  pairing.angle_accuracy_arcsec, the part no averaging removes.
- ringing: what is left of it when the driver declares the move settled must be smaller than what
  one image's corners resolve (corner noise / focal length / sqrt(corners)) or half of what its angles
  are known to anyway (the window mean's encoder noise), whichever is larger; otherwise the dwell
  that gets there is proposed. The tolerance must lie outside the noise (4 sigma + the reached error).
- clock: triggered exposures bracket each camera's clock (clock_offset.h); beyond
  clock.warn_offset_s it is a fix (chrony / PTP): the pairing takes the angles at the image stamp.
- cameras: every exposure delivered, the board seen at the camera's first pose of the plan, the
  scene still between exposures (the spread of repeated corners), the sharpness above the
  detector's refusal.
- the plan: its predicted 1-sigma with the measured corner and encoder noise beside the assumed.
"""
import math

GO, FIX, NOTE = "go", "fix this first", "note"
NOISE_RATIO = 1.3      # measured / assumed encoder noise beyond which the assumption is replaced
SHARPNESS_MARGIN = 1.5  # sharpness below this many times detection.min_sharpness is a note
ARCSEC = math.pi / (180.0 * 3600.0)
QUANTUM_ARCSEC = 0.01   # a per-sample sigma below this: the reading is constant at rest, not noise
IDENTICAL_PX = 1e-4     # a corner spread below this: the exposures are one frame (a file camera, a repeated frame)


class Finding:
    def __init__(self, item, subject, measured, assumed, verdict, todo="", fixed_by_proposal=False):
        self.item, self.subject, self.measured, self.assumed = item, subject, measured, assumed
        self.verdict, self.todo, self.fixed_by_proposal = verdict, todo, fixed_by_proposal

    def to_dict(self):
        return {"item": self.item, "subject": self.subject, "measured": self.measured, "assumed": self.assumed,
                "verdict": self.verdict, "todo": self.todo, "fixed_by_proposal": self.fixed_by_proposal}


def round_up(x, step):
    return round(math.ceil(x / step - 1e-9) * step, 6)


def median(values):
    v = sorted(values)
    return v[len(v) // 2] if v else float("nan")


def sig2(x):
    """Two significant digits (a measured sigma is known to a few per cent, not better)."""
    if not (x > 0):
        return 0.0
    e = math.floor(math.log10(x)) - 1
    return round(round(x / 10 ** e) * 10 ** e, 10)


def finite(x):
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def _step_moves(measured):
    for ax in measured.get("axes") or []:
        for mv in ax.get("moves") or []:
            yield ax["name"], mv


def corner_resolution_arcsec(measured, f_px, assumed_corner_px):
    """The smallest angle one image's corners resolve, over the cameras: corner noise / f / sqrt(N)
    (the measured noise where measured, else the assumed; N the corners seen at the first pose)."""
    best = None
    for c in measured.get("cameras") or []:
        f = f_px.get(c["name"])
        if not f:
            continue
        cn = c.get("corner_noise") or {}
        sigma = cn["sigma_px"] if cn.get("measured") and finite(cn.get("sigma_px")) and \
            cn["sigma_px"] >= IDENTICAL_PX else assumed_corner_px
        n = max(int((c.get("board") or {}).get("corners") or 0), 1)
        r = sigma / f / math.sqrt(n) / ARCSEC
        best = r if best is None else min(best, r)
    return best


def judge_turntable(measured, settle, findings, proposed, resolution_arcsec):
    """Encoder noise, ringing, settle and reached error. settle: config/turntable.yaml's settle."""
    assumed = measured.get("assumed") or {}
    a_noise = float(assumed.get("encoder_noise_arcsec", float("nan")))
    a_acc = float(assumed.get("angle_accuracy_arcsec", 0.0) or 0.0)
    sigmas, excess, window_means = [], [], []
    for ax in measured.get("axes") or []:
        n = ax.get("noise") or {}
        if not n.get("measured"):
            findings.append(Finding("encoder noise", ax["name"], "not measured", "%g\"" % a_noise, FIX,
                                    "no standstill to measure: %s" % n.get("note", "")))
            continue
        s, wm, white = n["sample_sigma_arcsec"], n["window_mean_sigma_arcsec"], n["white_window_mean_sigma_arcsec"]
        if s < QUANTUM_ARCSEC:
            findings.append(Finding("encoder noise", ax["name"], "%.3f\" (constant at rest)" % s, "%g\"" % a_noise, NOTE,
                                    "the reported angle does not vary at rest (a quantised or filtered reading, or an "
                                    "emulator): nothing to measure; the pairing keeps its %g\"" % a_noise))
            continue
        sigmas.append(s)
        window_means.append(wm)
        ratio = s / a_noise if a_noise > 0 else float("inf")
        text = "%.2f\" per sample, %.2f\" of a %g s mean (%d windows)" % (s, wm, measured.get("window_s", 0), n["windows"])
        if ratio > NOISE_RATIO:
            findings.append(Finding("encoder noise", ax["name"], text, "%g\"" % a_noise, FIX,
                                    "the pairing assumes %g\": the angles' sigmas would be too small and still images "
                                    "refused as moving; take pairing.encoder_noise_arcsec %g (--use-preflight)"
                                    % (a_noise, sig2(s)), True))
        elif ratio < 1.0 / NOISE_RATIO:
            findings.append(Finding("encoder noise", ax["name"], text, "%g\"" % a_noise, NOTE,
                                    "the pairing assumes %g\": the result's sigmas would be pessimistic; take "
                                    "pairing.encoder_noise_arcsec %g (--use-preflight)" % (a_noise, sig2(s)), True))
        else:
            findings.append(Finding("encoder noise", ax["name"], text, "%g\"" % a_noise, GO))
        if wm > 1.5 * white:
            e = math.sqrt(max(wm * wm - white * white, 0.0))
            excess.append(e)
            verdict = FIX if a_acc < e / NOISE_RATIO else GO
            findings.append(Finding("correlated encoder noise", ax["name"],
                                    "a %g s mean keeps %.2f\", white noise would leave %.2f\"" % (
                                        measured.get("window_s", 0), wm, white),
                                    "angle_accuracy %g\"" % a_acc, verdict,
                                    "" if verdict == GO else "averaging does not remove %.2f\" of it: take "
                                    "pairing.angle_accuracy_arcsec %g (--use-preflight)" % (e, sig2(e)), True))
    if sigmas:
        s = sig2(max(sigmas))
        proposed.setdefault("solver", {}).setdefault("pairing", {})["encoder_noise_arcsec"] = s
        proposed.setdefault("turntable", {}).setdefault("settle", {})["encoder_noise_arcsec"] = s
        # The planner's angle noise of one image: the pairing averages the window's samples, so an
        # image's angles carry the window mean's noise (measured: correlations included), not one sample's.
        proposed.setdefault("rig", {}).setdefault("turntable", {})["encoder_sigma_arcsec"] = sig2(max(window_means))
    if excess:
        proposed.setdefault("solver", {}).setdefault("pairing", {})["angle_accuracy_arcsec"] = max(a_acc, sig2(max(excess)))
    # What a left-over ringing must stay below: what one image's corners resolve, or half of what the
    # angles of an image are known to anyway (the window mean's encoder noise; a ringing of half of it
    # adds 12 % in quadrature), whichever is larger.
    means = [ax["noise"]["window_mean_sigma_arcsec"] for ax in measured.get("axes") or []
             if (ax.get("noise") or {}).get("measured") and ax["noise"]["sample_sigma_arcsec"] >= QUANTUM_ARCSEC]
    target = max([resolution_arcsec] + [0.5 * m for m in means])
    judge_settle(measured, settle, findings, proposed, target, max(sigmas) if sigmas else a_noise)


def judge_settle(measured, settle, findings, proposed, target_arcsec, noise_arcsec):
    dwell, tol = float(settle["dwell_s"]), float(settle["tolerance_arcsec"])
    moves = list(_step_moves(measured))
    failed = [(a, m) for a, m in moves if not m.get("success")]
    for a, m in failed:
        findings.append(Finding("move", a, "failed", "", FIX, "a %+g° step of the %s axis failed: %s"
                                % (m.get("step_deg", 0), a, m.get("message", ""))))
    for text in measured.get("failed_moves") or []:
        findings.append(Finding("move", "turntable", "failed", "", FIX, text + "; with the proposed settle values, run "
                                "the preflight again (--preflight --use-preflight this preflight.yaml)"))
    ok = [(a, m) for a, m in moves if m.get("success")]
    errs = [abs(m["reached_error_arcsec"]) for _, m in ok if finite(m.get("reached_error_arcsec"))]
    reached = max(errs) if errs else 0.0
    need_tol = round_up(4.0 * noise_arcsec + reached, 0.5) if finite(noise_arcsec) else tol
    new_tol = tol
    if tol < need_tol:
        new_tol = need_tol
        findings.append(Finding("settle tolerance", "turntable", "noise %.2f\"%s" % (
            noise_arcsec, ", reached within %.2f\"" % reached if errs else " (no move settled)"), "%g\"" % tol, FIX,
            "the band lies inside the encoder noise: the driver may never settle; take settle.tolerance_arcsec %g "
            "(--use-preflight)" % need_tol, True))
    elif ok:
        findings.append(Finding("reached vs commanded", "turntable", "within %.2f\"" % reached,
                                "tolerance %g\"" % tol, GO))
    if not ok:
        findings.append(Finding("ringing", "turntable", "not measured", "dwell %g s" % dwell, FIX,
                                "no short move settled; run the preflight again once the moves settle"))
        if new_tol != tol:
            proposed.setdefault("turntable", {}).setdefault("settle", {})["tolerance_arcsec"] = new_tol
        return
    resolved = [(a, m) for a, m in ok if (m.get("ringing") or {}).get("resolved")]
    settle_times = sorted(m["settle_time_s"] for _, m in ok if finite(m.get("settle_time_s")))
    st_med = settle_times[len(settle_times) // 2] if settle_times else float("nan")
    if not resolved:
        findings.append(Finding("ringing", "turntable", "none above the noise (settle %.2f s after the motion)" % st_med,
                                "dwell %g s" % dwell, GO))
        return
    # The median move: each move's left-over is an extrapolation of the fit to a few time constants,
    # and the largest of a dozen is the one the noise inflated most.
    left = median(m["left_at_settle_arcsec"] for _, m in resolved)
    # the dwell that gets the envelope below the target, at the new tolerance
    needs = []
    for _, m in resolved:
        r = m["ringing"]
        amp, tau = r["amplitude_arcsec"], r["time_constant_s"]
        u_req = tau * math.log(amp / target_arcsec) if amp > target_arcsec else 0.0
        entry = max(m["settle_time_s"] - dwell, 0.0)          # the band's entry, measured
        if new_tol > tol:
            entry = max(entry - tau * math.log(new_tol / tol), 0.0)
        needs.append(u_req - entry)
    new_dwell = max(round_up(max(median(needs), 0.0), 0.05), float(settle.get("standstill_window_s", 0.1)))
    rings = sorted(resolved, key=lambda am: am[1]["left_at_settle_arcsec"])[len(resolved) // 2][1]["ringing"]
    text = "%.2f\" left at the settle (%.1f\" %.1f Hz tau %.2f s; settled %.2f s after the motion)" % (
        left, rings["amplitude_arcsec"], rings["frequency_hz"], rings["time_constant_s"], st_med)
    if left > target_arcsec and new_dwell > dwell:
        findings.append(Finding("ringing", "turntable", text, "dwell %g s" % dwell, FIX,
                                "more than the %.2f\" an image's angles may take (what its corners resolve, or half "
                                "the encoders' window noise): take settle.dwell_s %g (--use-preflight)"
                                % (target_arcsec, new_dwell), True))
        proposed.setdefault("turntable", {}).setdefault("settle", {})["dwell_s"] = new_dwell
    elif new_dwell < dwell - 0.1:
        findings.append(Finding("ringing", "turntable", text, "dwell %g s" % dwell, NOTE,
                                "below the %.2f\" an image's angles may take earlier: settle.dwell_s %g would save "
                                "%.2f s a pose (--use-preflight)" % (target_arcsec, new_dwell, dwell - new_dwell),
                                True))
        proposed.setdefault("turntable", {}).setdefault("settle", {})["dwell_s"] = new_dwell
    else:
        findings.append(Finding("ringing", "turntable", text, "dwell %g s" % dwell, GO))
    if new_tol != tol:
        proposed.setdefault("turntable", {}).setdefault("settle", {})["tolerance_arcsec"] = new_tol
        proposed["turntable"]["settle"].setdefault("dwell_s", new_dwell)


def judge_camera(c, assumed, corner_sigma_px, findings, failed_moves=()):
    name = c["name"]
    pose = "outer %.2f° inner %.2f°" % tuple(c.get("first_pose_deg") or (0.0, 0.0))
    if c["captures"] == 0 and failed_moves:
        findings.append(Finding("exposures", name, "none: its first pose was not reached", "", FIX,
                                "the move to %s's first pose (%s) failed (see the turntable's findings)" % (name, pose)))
        return
    if c["captures"] == 0 or c["failed"] >= c["captures"]:
        why = (c.get("failures") or ["no exposure was asked of it"])[0]
        findings.append(Finding("exposures", name, "%d of %d failed" % (c["failed"], c["captures"]), "", FIX,
                                "no image from %s: %s (is its node or driver running, its topic right?)" % (name, why)))
        return
    if c["failed"]:
        findings.append(Finding("exposures", name, "%d of %d failed" % (c["failed"], c["captures"]), "", NOTE,
                                (c.get("failures") or [""])[0]))
    clock = c.get("clock") or {}
    warn = float(assumed.get("clock_warn_offset_s", 0.01))
    offset_ms = None
    if clock.get("bracketed"):
        # The exposure lies between the trigger's sending and its answer; a camera that stamps as
        # the trigger arrives (rig_camera does) gives the upper bound to within the request's
        # transit. That bound is also what the pairing suffers: a stamp this far after the trigger
        # at a standstill is a stamp this far from the exposure, whether the clock or the stamping.
        lo, up = clock["lower_ms"], clock["upper_ms"]
        offset_ms = up
        text = "%+.1f ms (stamp - trigger; the clock between %+.1f and %+.1f ms, %d triggers)" % (
            up, lo, up, clock.get("triggers", 0))
        if up > warn * 1e3:
            findings.append(Finding("clock", name, text, "within %g ms" % (warn * 1e3), FIX,
                                    "%s stamps its images %.0f ms after the trigger: its clock is ahead of the turntable "
                                    "host's (or it stamps late); synchronise it (chrony on every host against one "
                                    "server; PTP for hardware-stamped cameras)" % (name, up)))
        elif up < -warn * 1e3:
            findings.append(Finding("clock", name, text, "within %g ms" % (warn * 1e3), FIX,
                                    "%s's clock is at least %.0f ms BEHIND the turntable host's: synchronise it (chrony; "
                                    "PTP)" % (name, -up)))
        else:
            findings.append(Finding("clock", name, text, "within %g ms" % (warn * 1e3), GO))
    elif clock.get("measured"):
        ow = clock["one_way_offset_ms"]
        text = "at least %+.1f ms (streamed: delivery and a clock behind are not told apart)" % ow
        verdict = FIX if ow > warn * 1e3 else NOTE
        findings.append(Finding("clock", name, text, "within %g ms" % (warn * 1e3), verdict,
                                "%s's clock is %.0f ms ahead of the turntable host's: synchronise it (chrony; PTP)"
                                % (name, ow) if verdict == FIX else ""))
    if finite(c.get("delivery_ms")):
        lat = c["delivery_ms"] + (offset_ms or 0.0)
        max_lat = float(assumed.get("clock_max_latency_s", 0.5)) * 1e3
        findings.append(Finding("delivery", name, "%.1f ms exposure to arrival%s" % (
            lat, ", trigger round trip %.1f ms" % c["trigger_round_trip_ms"] if finite(c.get("trigger_round_trip_ms")) else ""),
            "below %g ms" % max_lat, FIX if lat > max_lat else GO,
            "images this late are refused by the pairing (clock.max_latency_s): a faster transport or a larger "
            "clock.max_latency_s" if lat > max_lat else ""))
    b = c.get("board") or {}
    if not b.get("seen"):
        findings.append(Finding("board at the first pose", name, "not seen (%s)" % (b.get("reason") or "no detection"),
                                "seen", FIX, "%s does not see the board at its first pose of the plan (%s): move the "
                                "board or the plan (rig file's placement), then run the preflight again" % (name, pose)))
        return
    findings.append(Finding("board at the first pose", name, "%d of %d corners, %.0f %% of the image" % (
        b["corners"], b["corners_total"], 100.0 * b["coverage"]), "seen", GO))
    ms = float(assumed.get("min_sharpness", 4.0))
    if finite(b.get("sharpness")):
        low = b["sharpness"] < SHARPNESS_MARGIN * ms
        findings.append(Finding("sharpness", name, "%.1f grey levels/px" % b["sharpness"], "refused below %g" % ms,
                                NOTE if low else GO, "close to the detector's refusal: focus the lens or add light"
                                if low else ""))
    cn = c.get("corner_noise") or {}
    if cn.get("measured"):
        s, shift = cn["sigma_px"], cn["max_shift_px"]
        text = "%.4f px over %d exposures (the detector says %.4f px)" % (s, cn["images"], cn.get("detector_sigma_px",
                                                                                              float("nan")))
        if s < IDENTICAL_PX:
            findings.append(Finding("corner noise", name, "%.5f px: the exposures are one frame" % s,
                                    "%g px" % corner_sigma_px, NOTE, "identical images (a file camera, or a camera "
                                    "that repeats its last frame): no corner noise to measure; the planner keeps %g px"
                                    % corner_sigma_px))
        elif shift > max(5.0 * s, 0.05):
            findings.append(Finding("corner noise", name, text + "; the scene moved by %.3f px" % shift,
                                    "%g px" % corner_sigma_px, FIX,
                                    "the corners moved between exposures at one standstill: fix the board and the "
                                    "rig against vibration"))
        else:
            findings.append(Finding("corner noise", name, text, "%g px" % corner_sigma_px, GO))
    else:
        findings.append(Finding("corner noise", name, "not measured", "%g px" % corner_sigma_px, NOTE,
                                cn.get("note", "")))


def judge(measured, settle, f_px, corner_sigma_px):
    """Findings and proposals from the measurements. settle: the turntable config's settle section;
    f_px: {camera: focal length px} (the nominal rig); corner_sigma_px: the planner's assumption.
    Returns (findings, proposed)."""
    findings, proposed = [], {}
    for p in measured.get("problems") or []:
        findings.append(Finding("measurement", "preflight", p, "", NOTE))
    sigmas = [c["corner_noise"]["sigma_px"] for c in measured.get("cameras") or []
              if (c.get("corner_noise") or {}).get("measured") and c["corner_noise"]["sigma_px"] >= IDENTICAL_PX]
    if sigmas:
        proposed.setdefault("rig", {}).setdefault("planning", {})["corner_sigma_px"] = sig2(max(sigmas))
    resolution = corner_resolution_arcsec(measured, f_px, max(sigmas) if sigmas else corner_sigma_px)
    judge_turntable(measured, settle, findings, proposed, resolution or 1.0)
    for c in measured.get("cameras") or []:
        judge_camera(c, measured.get("assumed") or {}, corner_sigma_px, findings, measured.get("failed_moves") or [])
    return findings, proposed


def merge_proposals(previous, proposed):
    """The proposals of a preflight run on a previous one's proposals: the previous values, with this
    run's over them (so that --use-preflight on the last one applies everything both found)."""
    out = {}
    for src in (previous or {}, proposed or {}):
        for section, keys in src.items():
            for group, values in keys.items():
                out.setdefault(section, {}).setdefault(group, {}).update(values)
    return out


def verdict(findings, proposals_taken=False):
    """go, or fix this first (with --use-preflight the findings its proposals fix do not count)."""
    for f in findings:
        if f.verdict == FIX and not (proposals_taken and f.fixed_by_proposal):
            return FIX
    return GO


def table(findings):
    """The findings as lines of a table for the console."""
    rows = [("", "item", "measured", "assumed", "verdict")] + [
        (f.subject, f.item, f.measured, f.assumed, f.verdict) for f in findings]
    w = [max(len(str(r[i])) for r in rows) for i in range(4)]
    lines = []
    for k, r in enumerate(rows):
        lines.append("  ".join(str(r[i]).ljust(w[i]) for i in range(4)) + "  " + r[4])
        if k == 0:
            lines.append("-" * (sum(w) + 8 + 14))
    todo = [f for f in findings if f.todo and f.verdict != GO]
    if todo:
        lines.append("")
        lines.extend("%s %s %s: %s" % ("FIX" if f.verdict == FIX else "note", f.subject, f.item, f.todo) for f in todo)
    return lines
