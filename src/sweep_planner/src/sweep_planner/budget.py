"""The best calibration within a time budget (issue 19): `plan_sweep --minutes M`, `sequencer --plan best`.

Given the nominal rig, the boards the lab owns (the rig description's `boards:`; without it, the
rig's own board) and the minutes available, choose the board placements (which board, how far,
in front of which camera), the poses of each placement and their order, counting every turntable
move (trapezoidal profile per axis, both axes together), the settle and the exposure of every
pose and the operator's time per placement change (planning.best.operator_s, default 60 s).

The search is greedy and every score comes from the predictor through the binding
(turntable_calibration_prediction's selectGrid and predict, mode "select"/"predict" of predictUncertainty):
  1. candidate placements: every board at every planning.best.distances_m in front of every
     camera of planning.best.facing (board centre on the camera's optical axis at the turntable's
     zero pose, its printed side facing the camera, its axes along the camera's);
  2. for a set of placements, the candidate poses are the lattice poses (turntable.step_deg, soft
     limits, planning.search_range_deg) where a camera sees the whole checkerboard by the margin,
     or at least planning.best.min_corners corners of a board with ids; the predictor's greedy
     (information model, the core's Jacobians) picks as many as the time left after the
     operator's changes allows, the plan is ordered (serpentine blocks) and timed, and the pose
     count shrunk until the timed plan fits;
  3. placements are added one at a time, each time the candidate that lowers the score most
     (score: the worst camera pair's max(rotation / goal, translation / goal), per axis, with the
     goals planning.best.target_rotation_arcsec / target_translation_mm), while one lowers it;
  4. the chosen plan is predicted again with the core (calibrate() and its covariance), including
     the lens model's projection uncertainty over the whole frame;
  5. (issue 32, mode continuous or auto) the same placements' lattices swept continuously
     (continuous.py: rows at constant speed while the cameras stream) within the same minutes: one
     pass over every lattice row, thinned to every k-th inner row of each block when it does not
     fit, repeated (each pass backwards) while another fits; predicted with the moving pairing's
     correlated angle errors (accuracy.predict_continuous). Auto takes the one whose score is lower.
"""
import copy
import math

import numpy as np
import turntable_calibration_py as tcp

from . import accuracy, continuous
from .planning import PlanningError, _lattice_candidates
from .rig import Placement

ARCSEC = math.pi / (180.0 * 3600.0)


# ---------------------------------------------------------------------------------------------
# Time


def move_seconds(d_rad, vmax_deg, acc_deg):
    """Time of a trapezoidal move over |d| (rad) on one axis, rest to rest (the core's motion model,
    motion_profile.h, limits in deg/s and deg/s²)."""
    return tcp.trapezoidMoveSeconds(math.degrees(d_rad), vmax_deg, acc_deg)


def plan_seconds(rig, plan, best=None, operator_s=None):
    """(turntable seconds, operator seconds) of a plan: from the zero pose through every pose in
    order and back to zero, both axes moving together (the slower counts), each pose settled and
    exposed; the operator's time per placement change (segments after the first)."""
    b = dict(rig.best, **(best or {}))
    vmax, acc = b["max_velocity_deg_s"], b["acceleration_deg_s2"]
    per_pose = b["settle_s"] + b["exposure_s"]
    t, here = 0.0, (0.0, 0.0)
    poses = plan.poses()
    for p in poses + [None]:
        q = (0.0, 0.0) if p is None else (p.outer, p.inner)
        t += max(move_seconds(q[0] - here[0], vmax, acc), move_seconds(q[1] - here[1], vmax, acc))
        here = q
    t += per_pose * len(poses)
    op = b["operator_s"] if operator_s is None else operator_s
    return t, op * max(0, len(plan.segments) - 1)


# ---------------------------------------------------------------------------------------------
# Candidate placements


def boards_of(rig):
    """The boards the lab owns: the rig's `boards:`, else the rig's own board."""
    if rig.boards:
        return list(rig.boards)
    return [rig.placement_board(Placement("board0", np.eye(4)))]


def select_boards(rig, names):
    """The rig's boards named in a comma-separated list (None: every board); PlanningError naming
    the unknown one."""
    have = boards_of(rig)
    if not names:
        return have
    out = []
    for n in (x for x in names.split(",") if x):
        b = next((q for q in have if q.name == n), None)
        if b is None:
            raise PlanningError("--boards: no board %r in %s (boards: %s)" % (n, rig.source, ", ".join(q.name for q in have)))
        out.append(b)
    return out


def placement_in_front(rig, board, camera, distance):
    """The placement of `board` with its centre `distance` m along `camera`'s optical axis at the
    turntable's zero pose, the printed side facing the camera, board x/y along the camera's x/y."""
    T_cb = np.eye(4)
    T_cb[:3, 3] = np.array([0.0, 0.0, distance]) - board.centre()
    T = rig.cameras[camera].T_platform_camera @ T_cb  # T_B_P(0, 0) = identity (nominal turntable)
    name = "%s_%s_%dcm" % (board.name, camera, int(round(distance * 100)))
    prompt = ("put the board %s (%s) %.2f m in front of %s: its centre on %s's optical axis with the "
              "turntable at zero, the printed side facing the camera, its rows along the image rows"
              % (board.name, board.describe(), distance, camera, camera))
    return Placement(name, T, prompt, board)


def candidate_placements(rig, boards=None, cameras=None):
    cams = list(cameras or rig.best.get("facing") or list(rig.cameras))
    out = []
    for b in boards or boards_of(rig):
        for c in cams:
            for d in rig.best["distances_m"]:
                out.append(placement_in_front(rig, b, c, d))
    return out


def placement_margin_px(rig, board, camera, placement):
    """Pixels a board's corners can move in the image when the operator puts it
    planning.best.placement_shift_m and placement_tilt_deg (1-sigma per axis) off the instruction:
    the shift seen from the board's distance, plus the tilt's change of depth over the board's
    half diagonal (twice the 1-sigma, nominal focal length)."""
    c = rig.cameras[camera]
    centre = placement.T_base_board[:3, :3] @ board.centre() + placement.T_base_board[:3, 3]
    d = max(1e-3, float(np.linalg.norm(centre - c.T_platform_camera[:3, 3])))
    half = float(np.linalg.norm(board.centre()[:2])) + board.spec.square_size
    shift = rig.best["placement_shift_m"] / d
    tilt = math.radians(rig.best["placement_tilt_deg"]) * half / d
    return 2.0 * c.f_px * (shift + tilt)


def placement_candidates(rig, placement, cams):
    """The lattice poses of one placement, per camera: [(placement, camera, i, j, outer, inner)]. A
    board seen in part (ChArUco, AprilGrid) is searched at planning.best.partial_step_deg: its views
    change slowly with the angles and thousands of 3-degree poses would cost time, not accuracy."""
    board = rig.placement_board(placement)
    step = math.radians(rig.best["partial_step_deg"]) if board.partial else rig.step
    out = []
    for cam in cams:
        r = rig
        if not board.partial:
            # A board that must be seen whole keeps clear of the image border by the margin plus what
            # the operator's placement error can move it in this camera (planning.best.placement_*).
            r = copy.copy(rig)
            r.margin_px = rig.margin_px + placement_margin_px(rig, board, cam, placement)
        try:
            for (i, j, b, a) in _lattice_candidates(r, cam, placement, step=step):
                out.append((placement.name, cam, i, j, b, a))
        except PlanningError:
            continue  # this camera never sees this placement
    return out


def rig_with(rig, placements):
    r = copy.copy(rig)
    r.placements = list(placements)
    return r


# ---------------------------------------------------------------------------------------------
# The search


def _score(pred, best):
    pairs = pred.get("camera_to_camera") or []
    if not pairs or not pred.get("usable", True):
        return float("inf")
    gr, gt = best["target_rotation_arcsec"], best["target_translation_mm"]
    s = 0.0
    for p in pairs:
        r, t = p.get("rotation_sigma_arcsec"), p.get("translation_sigma_mm")
        if r is None or t is None or any(v is None for v in list(r) + list(t)):
            return float("inf")
        s = max(s, max(r) / gr, max(t) / gt)
    return s


class Trial:
    """One set of placements planned within the budget."""

    def __init__(self, placements, plan, answer, turntable_s, operator_s, candidates, score, budget_s):
        self.placements, self.plan, self.answer = placements, plan, answer
        self.turntable_s, self.operator_s = turntable_s, operator_s
        self.candidates, self.score, self.budget_s = candidates, score, budget_s

    @property
    def total_s(self):
        return self.turntable_s + self.operator_s


def plan_placements(rig, placements, seconds, sigma, cams, log=None, cand_cache=None):
    """The best poses of these placements within `seconds` (turntable + operator): a Trial, or None
    when nothing fits."""
    best = rig.best
    r = rig_with(rig, placements)
    op = best["operator_s"] * max(0, len(placements) - 1)
    budget = seconds - op
    if budget <= 0:
        return None
    cand = []
    for pl in placements:
        key = pl.name
        if cand_cache is not None and key in cand_cache:
            cand += cand_cache[key]
            continue
        c = placement_candidates(rig, pl, cams)
        if cand_cache is not None:
            cand_cache[key] = c
        cand += c
    if not cand or not all(any(c[1] == cam for c in cand) for cam in cams):
        return None  # some camera sees none of these placements
    steps = [math.radians(best["partial_step_deg"]) if rig.placement_board(pl).partial else rig.step
             for pl in placements]
    per_pose = (move_seconds(sum(steps) / len(steps), best["max_velocity_deg_s"], best["acceleration_deg_s2"])
                + best["settle_s"] + best["exposure_s"])
    n = min(len(cand), int(budget // per_pose))
    if n < 3 * len(cams):
        return None
    rig_req = accuracy.rig_request(r, sigma, cams)
    trial = None
    for _ in range(3):
        req = {"mode": "select", "rig": rig_req,
               "poses": [{"camera": c, "placement": pn, "outer": b, "inner": a} for (pn, c, _, _, b, a) in cand],
               "select": {"target_rotation_arcsec": best["target_rotation_arcsec"],
                          "target_translation_mm": best["target_translation_mm"], "max_poses": int(n),
                          "fill_budget": True, "batch": max(1, n // 25), "verify": False}}
        ans = accuracy.run_predictor(req)
        chosen = [cand[k] for k in ans["chosen"]]
        # The greedy's picks in order: a prefix is the greedy's choice for a smaller budget. The
        # longest prefix whose ordered plan fits.
        def timed(k):
            plan = accuracy.plan_from_poses(r, "best", chosen[:k], with_coverage=False)
            return plan, plan_seconds(r, plan)[0]
        plan, tt = timed(len(chosen))
        k = len(chosen)
        if tt > budget:
            lo, hi = 0, len(chosen)  # timed(lo) fits, timed(hi) does not
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if timed(mid)[1] <= budget:
                    lo = mid
                else:
                    hi = mid
            k = lo
            if k < 3 * len(cams):
                return None
            plan, tt = timed(k)
        sel = ans["selected"]
        if k < len(chosen):  # the prefix's own prediction (information model)
            sel = accuracy.run_predictor({"mode": "predict", "method": "information", "rig": rig_req,
                                          "poses": accuracy._pose_dicts(plan.poses())})
        trial = Trial(placements, accuracy.plan_from_poses(r, "best", chosen[:k]), dict(ans, selected=sel), tt, op,
                      len(cand), _score(sel, best), seconds)
        # Most of the time left unused while candidates remain: plan again with more poses.
        if k < len(chosen) or len(chosen) >= len(cand) or tt >= 0.97 * budget:
            break
        n = min(len(cand), int(n * budget / max(tt, 1e-9)))
    return trial


MODES = ("stop-and-go", "continuous", "auto")


class ContinuousTrial:
    """The continuous version of a set of placements within the budget."""

    def __init__(self, plan, prediction, turntable_s, operator_s, passes, row_step, score, budget_s):
        self.plan, self.prediction = plan, prediction
        self.turntable_s, self.operator_s = turntable_s, operator_s
        self.passes, self.row_step, self.score, self.budget_s = passes, row_step, score, budget_s

    @property
    def total_s(self):
        return self.turntable_s + self.operator_s


def _thinned(blocks, k):
    """Every k-th inner row (lattice index j) of each block, the middle ones kept first."""
    if k <= 1:
        return blocks
    out = {}
    for key, blk in blocks.items():
        js = sorted(set(j for (_, j, _, _) in blk))
        keep = set(js[(len(js) % k) // 2::k])
        out[key] = [p for p in blk if p[1] in keep]
    return out


def continuous_version(rig, placements, seconds, sigma, cams, log=None):
    """The placements' lattices (placement_candidates: the stop-and-go search's) swept continuously
    within `seconds` of turntable + operator time: a ContinuousTrial, or None when not even every
    k-th row fits."""
    r = rig_with(rig, placements)
    op = rig.best["operator_s"] * max(0, len(placements) - 1)
    budget_s = seconds - op
    if budget_s <= 0:
        return None
    blocks = {}
    for pl in placements:
        for (pn, cam, i, j, b, a) in placement_candidates(rig, pl, cams):
            blocks.setdefault((pn, cam), []).append((i, j, b, a))
    if not blocks:
        return None
    speeds = continuous.block_speeds(r, blocks)

    def make(blk, passes):
        try:
            pl = continuous.make_continuous_plan(r, cameras=cams, blocks=blk, passes=passes, speeds=speeds,
                                                 with_coverage=False)
        except PlanningError:
            return None, float("inf")
        return pl, continuous.continuous_seconds(r, pl)

    k = 1
    plan, tt = make(blocks, 1)
    while plan is not None and tt > budget_s and k < 64:
        k += 1
        plan, tt = make(_thinned(blocks, k), 1)
    if plan is None or tt > budget_s:
        return None
    blk = _thinned(blocks, k)
    passes = 1
    while True:
        p2, t2 = make(blk, passes + 1)
        if p2 is None or t2 > budget_s:
            break
        plan, tt, passes = p2, t2, passes + 1
    if log:
        log("  continuous: %d rows (every %d. inner row, %d pass(es)), %d frames, turntable %.1f min"
            % (len(plan.rows), k, passes, len(plan.poses()), tt / 60))
    plan = continuous.make_continuous_plan(r, cameras=cams, blocks=blk, passes=passes, speeds=speeds)
    pred = accuracy.predict_continuous(r, plan, sigma, cams)
    return ContinuousTrial(plan, pred, tt, op, passes, k, _score(pred, rig.best), seconds)


def _worst_pair(pred):
    return accuracy._worst(pred)


def compare_modes(stop, stop_pred, cont):
    """Lines comparing the stop-and-go plan with its continuous version: usable images per minute of
    turntable time, the worst camera-to-camera 1-sigma, which wins and by how much."""
    out = []
    sr, st_ = _worst_pair(stop_pred)
    s_img = stop_pred.get("num_images", len(stop.plan.poses()))
    out.append("stop-and-go: %d usable images in %.1f min of turntable time (%.0f per minute); camera-to-camera "
               "1-sigma up to %.2f arcsec, %.4f mm (score %.3f)"
               % (s_img, stop.turntable_s / 60, 60 * s_img / max(stop.turntable_s, 1e-9), sr, st_, stop.score))
    if cont is None:
        out.append("continuous: no continuous version of these placements fits in the budget")
        return out
    cr, ct = _worst_pair(cont.prediction)
    c_img = cont.prediction.get("num_images", 0)
    out.append("continuous:  %d usable images in %.1f min of turntable time (%.0f per minute; %d rows, every %s inner "
               "row, %d pass(es)); camera-to-camera 1-sigma up to %.2f arcsec, %.4f mm (score %.3f)"
               % (c_img, cont.turntable_s / 60, 60 * c_img / max(cont.turntable_s, 1e-9), len(cont.plan.rows),
                  "" if cont.row_step == 1 else "%d." % cont.row_step, cont.passes, cr, ct, cont.score))
    if math.isfinite(cont.score) and math.isfinite(stop.score):
        win = "continuous" if cont.score < stop.score else "stop-and-go"
        ratio = (stop.score / cont.score) if win == "continuous" else (cont.score / stop.score)
        rate = (c_img / max(cont.turntable_s, 1e-9)) / max(s_img / max(stop.turntable_s, 1e-9), 1e-12)
        out.append("%s wins: its score is %.2f x lower; continuous gives %.1f x the usable images per minute of turntable "
                   "time, rotation 1-sigma x %.2f, translation x %.2f of stop-and-go's"
                   % (win, ratio, rate, cr / sr if sr else float("nan"), ct / st_ if st_ else float("nan")))
    return out


class BestPlan:
    def __init__(self, trial, prediction, history, messages, corner_sigma_px, minutes, continuous_trial=None,
                 mode="stop-and-go", stop_prediction=None, comparison=()):
        self.trial, self.prediction, self.history = trial, prediction, history
        self.messages, self.corner_sigma_px, self.minutes = messages, corner_sigma_px, minutes
        self.continuous, self.mode = continuous_trial, mode
        self.stop_prediction = prediction if stop_prediction is None else stop_prediction
        self.comparison = list(comparison)

    @property
    def plan(self):
        return self.continuous.plan if self.mode == "continuous" else self.trial.plan

    @property
    def placements(self):
        return self.trial.placements


def plan_best(rig, minutes, boards=None, corner_sigma_px=None, cameras=None, operator_s=None, log=None,
              mode="stop-and-go"):
    """The best plan within `minutes` (turntable + operator time): a BestPlan. mode "continuous" or
    "auto" also plans the same placements swept continuously (continuous_version) and takes it
    (auto: when its score is lower). Raises PlanningError when no plan fits."""
    if not minutes or minutes <= 0:
        raise PlanningError("best plan: give --minutes M (> 0), the time budget")
    if mode not in MODES:
        raise PlanningError("best plan: mode must be one of %s, got %r" % (", ".join(MODES), mode))
    sigma = accuracy.corner_sigma(rig, corner_sigma_px)
    cams = list(rig.cameras) if cameras is None else list(cameras)
    if len(cams) < 2:
        raise PlanningError("best plan: camera-to-camera accuracy needs at least two cameras")
    rig = copy.copy(rig)
    rig.best = dict(rig.best)
    if operator_s is not None:
        if operator_s < 0:
            raise PlanningError("--operator-seconds must be >= 0")
        rig.best["operator_s"] = float(operator_s)
    seconds = 60.0 * minutes
    cands = candidate_placements(rig, boards)
    cache, history = {}, []
    chosen, current = [], None
    pool = list(cands)
    for rnd in range(int(rig.best["max_placements"])):
        trials = []
        for c in pool:
            if any(c.name == p.name for p in chosen):
                continue
            t = plan_placements(rig, chosen + [c], seconds, sigma, cams, log, cache)
            if t is not None:
                trials.append((t.score, c.name, t))
                if log:
                    log("  best plan: %s + %s: %d poses, score %.3f" % (
                        "+".join(p.name for p in chosen) or "(none)", c.name, len(t.plan.poses()), t.score))
        if not trials:
            break
        trials.sort(key=lambda x: (x[0], x[1]))
        score, name, t = trials[0]
        if current is not None and not score < current.score * 0.98:  # a change must gain 2 %
            history.append((rnd + 1, name, score, False))
            break
        history.append((rnd + 1, name, score, True))
        current = t
        chosen = list(t.placements)
        # the next rounds try only the most promising candidates of this one (and what is left)
        pool = [cands_by for cands_by in cands if cands_by.name in [x[1] for x in trials[:6]]]
    if current is None:
        raise PlanningError("best plan: no plan fits in %.1f minutes (one placement needs at least 3 poses per "
                            "camera of %s, and every camera must see a board)" % (minutes, ", ".join(cams)))
    r = rig_with(rig, current.placements)
    pred = accuracy.predict_plan(r, current.plan, sigma, cams)
    msgs = []
    if not pred.get("usable"):
        # The core's solve on the exact corners failed (its words in the prediction's errors): the
        # information model's figures of the same plan (the core's Jacobians) stand in, and say so.
        info = dict(current.answer.get("selected") or {})
        info["errors"] = []
        info["warnings"] = ["the core's solve on this plan's exact corners failed (%s); these are the "
                            "information model's sigmas (the core's Jacobians and covariance at the nominal "
                            "values, equal to the core's within 2 %% where both run)"
                            % "; ".join(e.replace("\n", " ") for e in pred.get("errors") or ["not usable"])]
        pred = info
    msgs += limiting(rig, current, pred, sigma, seconds, history)
    if mode == "stop-and-go":
        return BestPlan(current, pred, history, msgs, sigma, minutes)
    ct = continuous_version(rig, current.placements, seconds, sigma, cams, log)
    stop_score = _score(pred, rig.best)
    stop = copy.copy(current)
    stop.score = stop_score
    comparison = compare_modes(stop, pred, ct)
    if mode == "continuous" and ct is None:
        raise PlanningError("best plan, mode continuous: no continuous sweep of the placements %s fits in %.1f minutes"
                            % (", ".join(p.name for p in current.placements), minutes))
    take = "continuous" if (ct is not None and (mode == "continuous" or ct.score < stop_score)) else "stop-and-go"
    triggered = [c for c in (cams or list(rig.cameras)) if rig.cameras[c].trigger or rig.cameras[c].trigger_service
                 or rig.cameras[c].trigger_topic]
    if take == "continuous" and mode == "auto" and triggered:
        # a continuous sweep streams its frames: triggered cameras cannot run it as they are
        comparison.append("taken: stop-and-go (--mode auto): continuous is predicted better, but it needs free-running "
                          "cameras and %s %s triggered in %s (set trigger: false and a frame rate, or give --mode "
                          "continuous with cameras that stream)" % (", ".join(triggered),
                                                                    "is" if len(triggered) == 1 else "are", rig.source))
        take = "stop-and-go"
    else:
        comparison.append("taken: %s (--mode %s)" % (take, mode))
    if take == "continuous":
        return BestPlan(current, ct.prediction, history, msgs, sigma, minutes, ct, "continuous", pred, comparison)
    return BestPlan(current, pred, history, msgs, sigma, minutes, ct, "stop-and-go", pred, comparison)


def limiting(rig, trial, pred, sigma, seconds, history):
    """Words: the plan's time, how it scores against the goals, and which constraint limits it."""
    best = rig.best
    out = []
    tt, op = trial.turntable_s, trial.operator_s
    out.append("time: turntable %.1f min (%d poses: moves, %.1f s settle + %.1f s exposure each), operator %.1f min "
               "(%d placement change(s) x %.0f s); total %.1f of %.1f min"
               % (tt / 60, len(trial.plan.poses()), best["settle_s"], best["exposure_s"], op / 60,
                  max(0, len(trial.plan.segments) - 1), best["operator_s"], (tt + op) / 60, seconds / 60))
    gr, gt = best["target_rotation_arcsec"], best["target_translation_mm"]
    worst = None
    for p in pred.get("camera_to_camera") or []:
        r, t = p["rotation_sigma_arcsec"], p["translation_sigma_mm"]
        if r is None or t is None or None in r or None in t:
            continue
        for i, ax in enumerate("xyz"):
            for kind, v, g in (("rotation about %s" % ax, r[i], gr), ("translation along %s" % ax, t[i], gt)):
                if worst is None or v / g > worst[0]:
                    worst = (v / g, "%s -> %s %s" % (p["from"], p["to"], kind), v, g)
    if worst is not None:
        unit = "arcsec" if worst[1].split()[3] == "rotation" else "mm"
        out.append("goal (1-sigma per axis, every camera pair) %.3g arcsec and %.3g mm: %s; the largest ratio is "
                   "%s, %.3g %s (%.2f x its goal)"
                   % (gr, gt, "MET" if worst[0] <= 1.0 else "not met", worst[1], worst[2], unit, worst[0]))
    enc = float(getattr(rig, "encoder_sigma_arcsec", 0.0))
    if enc > 0 and worst is not None:
        # The encoder noise's share: the same plan predicted (information model) without it.
        r = rig_with(rig, trial.placements)
        req = accuracy.rig_request(r, sigma)
        req["encoder_sigma_arcsec"] = 0.0
        cams = [c["name"] for c in req["cameras"]]
        quiet = accuracy.run_predictor({"mode": "predict", "method": "information", "rig": req,
                                        "poses": accuracy._pose_dicts(trial.plan.poses())})
        loud = trial.answer.get("selected") or {}
        shares = []
        for pq, pl in zip(quiet.get("camera_to_camera") or [], loud.get("camera_to_camera") or []):
            for key in ("rotation_sigma_arcsec", "translation_sigma_mm"):
                for a, b in zip(pq[key], pl[key]):
                    if a is not None and b:
                        shares.append(max(0.0, 1.0 - (a / b) ** 2))
        if shares:
            sh = max(shares)
            out.append("the turntable's encoder noise (%.2g arcsec per angle, turntable.encoder_sigma_arcsec) is up to "
                       "%.0f %% of a camera-to-camera variance%s" % (enc, 100 * sh,
                                                                    ": LIMITED BY THE ENCODERS, more poses gain little"
                                                                    if sh > 0.5 else ""))
    all_used = len(trial.plan.poses()) >= trial.candidates
    hist = trial.answer.get("history") or []
    if all_used:
        out.append("limited by the poses available, not the time: every one of the %d lattice poses where a camera "
                   "sees these boards within the soft limits is in the plan; more placements, wider soft limits or a "
                   "finer step would help" % trial.candidates)
    else:
        gain = ""
        if len(hist) >= 2:
            (n1, r1, _), (n2, r2, _) = hist[-2], hist[-1]
            if n2 > n1 and r1 and r2:
                gain = ("; the last %d poses (%.1f min) lowered the worst rotation sigma by %.1f %%"
                        % (n2 - n1, (n2 - n1) * (tt / max(1, len(trial.plan.poses()))) / 60, 100 * (1 - r2 / r1)))
        out.append("limited by the time: %d of %d candidate poses fit%s (sigma falls about as 1/sqrt(time) from "
                   "here; the corner noise assumed, %.3g px, scales every sigma)"
                   % (len(trial.plan.poses()), trial.candidates, gain, sigma))
    if history and not history[-1][3]:
        out.append("another placement (best candidate %s) would not pay for its %.0f s of operator time and the "
                   "poses it takes from the others (score %.3f against %.3f)"
                   % (history[-1][1], best["operator_s"], history[-1][2], trial.score))
    elif len(trial.placements) >= int(best["max_placements"]):
        out.append("the search stopped at planning.best.max_placements = %d placements" % best["max_placements"])
    return out


def format_best(bp, rig=None):
    """The lines plan_sweep --minutes and sequencer --plan best print under the plan."""
    cont = bp.mode == "continuous"
    lines = ["best plan for %.1f minutes%s: %d placement(s), %d %s" % (
        bp.minutes, " (continuous)" if cont else "", len(bp.placements),
        len(bp.plan.rows) if cont else len(bp.plan.poses()), "rows" if cont else "poses")]
    for seg in bp.plan.segments:
        pl = next(p for p in bp.placements if p.name == seg.name)
        t = pl.T_base_board
        n = (("%d rows, %d frames" % (sum(1 for r in bp.plan.rows if r.segment == seg.name), len(seg.poses))) if cont
             else "%d poses" % len(seg.poses))
        lines.append("  placement %s: %s; board %s; corner (0,0) at (%.3f, %.3f, %.3f) m in turntable_base"
                     % (seg.name, n, pl.board.describe() if pl.board else "board", t[0, 3], t[1, 3], t[2, 3]))
        lines.append("    operator: %s" % pl.prompt)
    if bp.continuous is not None or bp.comparison:
        lines.append(accuracy.format_prediction(bp.stop_prediction, bp.corner_sigma_px,
                                                "predicted 1-sigma of the stop-and-go plan"))
        if bp.continuous is not None:
            lines.append(accuracy.format_prediction(bp.continuous.prediction, bp.corner_sigma_px,
                                                    "predicted 1-sigma of the continuous plan (the moving "
                                                    "pairing's correlated angle errors)"))
    else:
        lines.append(accuracy.format_prediction(bp.prediction, bp.corner_sigma_px, "predicted 1-sigma of the best plan"))
    for c in bp.prediction.get("cameras") or []:
        mx, rms = c.get("projection_sigma_max_px"), c.get("projection_sigma_rms_px")
        if mx is not None:
            lines.append("  %s lens model over the whole frame (projection 1-sigma, 16 x 9 grid, corners included): "
                         "RMS %.4f px, max %.4f px" % (c["name"], rms, mx))
    lines.extend(("stop-and-go " + m) if bp.comparison and m.startswith("time:") else m for m in bp.messages)
    lines.extend(bp.comparison)
    lines.append("placement search: " + "; ".join("round %d %s score %.3f%s" % (r, n, s, "" if k else " (not taken)")
                                                  for (r, n, s, k) in bp.history))
    return "\n".join(lines)


def predicted_extra(bp):
    """predicted.yaml's extra keys of a best plan: the budget, the times, the lens models."""
    chosen = bp.continuous if bp.mode == "continuous" else bp.trial
    return {"budget": {"minutes": bp.minutes, "mode": bp.mode, "turntable_s": round(chosen.turntable_s, 1),
                       "operator_s": round(chosen.operator_s, 1), "placements": [p.name for p in bp.placements]},
            "lens_model_projection_sigma_px": {
                c["name"]: {"rms": c.get("projection_sigma_rms_px"), "max": c.get("projection_sigma_max_px")}
                for c in bp.prediction.get("cameras") or []},
            "limits": list(bp.messages)}
