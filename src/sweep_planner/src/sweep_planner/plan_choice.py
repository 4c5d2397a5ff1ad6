"""The plan options turned into a plan, written once: the sequencer, plan_sweep, the sim's and the
real rig's entry points and make_sim_bag.py all call plan_from_options, so that one set of options
gives one plan and one set of figures wherever it is given.

    chosen = plan_from_options(rig, options, cameras=None)
    chosen.plan          the Plan (sweep_planner.planning)
    chosen.rig           the rig it was planned on (a best plan's: with its own placements)
    chosen.preamble      lines to print before the plan (a verification plan's minimum detectable change)
    chosen.messages      lines to print after it (a planned plan's target, a best plan's figures)
    chosen.prediction    the predictor's answer the planner already made (planned, best), else None
    chosen.best, chosen.verification, chosen.accuracy   the planner's own result (BestPlan, ...)

`options` is any object with the plan options' attributes (capture_sequencer.plan_options' names:
plan, plan_file, target_rotation_arcsec, target_translation_mm, max_poses, calibration,
false_alarm_rate, corner_sigma_px, minutes, operator_seconds, boards, mode, continuous_lattice); a
missing attribute is the
option not given. The corner noise not given is the rig description's planning.corner_sigma_px
(accuracy.corner_sigma). Bad options raise PlanningError naming the option; the predictor's failure
raises accuracy.PredictorError.
"""
import math

from . import accuracy
from .planning import PlanningError, make_plan

KINDS = ("paper", "coverage", "planned", "verify", "best", "continuous")
MODES = ("stop-and-go", "continuous", "auto")  # --plan best / --minutes: which sweep (budget.plan_best)
DEFAULT_KIND = "paper"


class ChosenPlan:
    def __init__(self, kind, plan, rig, corner_sigma_px, preamble=(), messages=(), prediction=None, best=None,
                 verification=None, accuracy_plan=None):
        self.kind, self.plan, self.rig, self.corner_sigma_px = kind, plan, rig, corner_sigma_px
        self.preamble, self.messages = list(preamble), list(messages)
        self.prediction, self.best, self.verification, self.accuracy = prediction, best, verification, accuracy_plan


def _option(options, name, default=None):
    v = getattr(options, name, None)
    return default if v is None else v


def plan_from_options(rig, options, cameras=None, log=None, with_advice=True):
    """The plan the options ask for on `rig` (a Rig of sweep_planner.rig; not changed): a ChosenPlan.
    A plan file (options.plan_file) replaces the named plan; a best plan's file brings its placements."""
    sigma = accuracy.corner_sigma(rig, _option(options, "corner_sigma_px"))
    plan_file = _option(options, "plan_file")
    kind = _option(options, "plan", DEFAULT_KIND)
    if plan_file:
        import copy
        r = copy.copy(rig)  # load_plan_file puts a best plan's placements on the rig it is given
        r.placements = list(rig.placements)
        return ChosenPlan("file", accuracy.load_plan_file(plan_file, r), r, sigma)
    if kind not in KINDS:
        raise PlanningError("unknown plan %r (expected one of %s, or a plan file)" % (kind, ", ".join(KINDS)))
    if kind == "verify":
        from . import verification
        calibration = _option(options, "calibration")
        if not calibration:
            raise PlanningError("--plan verify needs --calibration FILE (the calibration.yaml to verify)")
        far = _option(options, "false_alarm_rate", verification.DEFAULT_FALSE_ALARM_RATE)
        if not (0.0 < far < 0.5):
            raise PlanningError("--false-alarm-rate must lie in (0, 0.5)")
        vp = verification.plan_verification(rig, calibration, sigma, far, cameras=cameras)
        return ChosenPlan(kind, vp.plan, rig, sigma, preamble=verification.format_verification(vp).split("\n"),
                          verification=vp)
    if kind == "continuous":
        from . import continuous
        lattice = _option(options, "continuous_lattice", rig.continuous["lattice"])
        plan = continuous.make_continuous_plan(rig, lattice, cameras)
        return ChosenPlan(kind, plan, rig, sigma, preamble=continuous.format_continuous(rig, plan, per_row=False)
                          .split("\n")[1:])
    if kind == "best":
        from . import budget
        minutes = _option(options, "minutes")
        if minutes is None or not minutes > 0:
            raise PlanningError("--plan best needs --minutes M (> 0), the time budget")
        mode = _option(options, "mode", "auto")
        if mode not in MODES:
            raise PlanningError("--mode: expected one of %s, got %r" % (", ".join(MODES), mode))
        bp = budget.plan_best(rig, minutes, budget.select_boards(rig, _option(options, "boards")), sigma, cameras,
                              _option(options, "operator_seconds"), log=log, mode=mode)
        return ChosenPlan(kind, bp.plan, budget.rig_with(rig, bp.placements), sigma,
                          messages=budget.format_best(bp, rig).split("\n"), prediction=bp.prediction, best=bp)
    if kind == "planned":
        tr, tt = _option(options, "target_rotation_arcsec"), _option(options, "target_translation_mm")
        max_poses = _option(options, "max_poses")
        for name, x in (("--target-rotation-arcsec", tr), ("--target-translation-mm", tt)):
            if x is not None and not (x > 0 and math.isfinite(x)):
                raise PlanningError("%s must be > 0" % name)
        if max_poses is not None and max_poses < 1:
            raise PlanningError("--max-poses must be >= 1")
        ap = accuracy.plan_for_accuracy(rig, tr, tt, max_poses, sigma, cameras, with_advice=with_advice, log=log)
        return ChosenPlan(kind, ap.plan, rig, sigma, messages=ap.messages, prediction=ap.prediction,
                          accuracy_plan=ap)
    return ChosenPlan(kind, make_plan(rig, kind, cameras), rig, sigma)
