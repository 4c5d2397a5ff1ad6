"""plan_sweep: the grid that reaches a requested accuracy with the fewest poses (issue 9).

    rosrun sweep_planner plan_sweep --rig config/rig_nominal.yaml \\
        --target-rotation-arcsec 10 --target-translation-mm 0.1 [--max-poses N] \\
        [--output plan.yaml] [--predicted predicted.yaml]

Prints the plan, the predicted 1-sigma beside it, and, when the target cannot be met, what would
meet it (re-predicted). Exit codes: 0 target met (or budget planned), 1 target not met, 2 bad input,
3 predictor missing or failed.
"""
import argparse
import sys

from . import accuracy
from .planning import PlanningError, format_plan, make_plan
from .rig import ConfigError, load_rig


def build_parser(prog="rosrun sweep_planner plan_sweep"):
    p = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    p.add_argument("--rig", required=True, help="nominal rig description (config/rig_nominal.yaml)")
    p.add_argument("--target-rotation-arcsec", type=float, help="camera-to-camera rotation, 1-sigma per axis")
    p.add_argument("--target-translation-mm", type=float, help="camera-to-camera translation, 1-sigma per axis")
    p.add_argument("--max-poses", type=int, help="pose budget (alone: the best accuracy with this many poses)")
    p.add_argument("--minutes", type=float,
                   help="time budget: the best plan (placements of the rig's boards, poses, order) whose turntable "
                        "and operator time fit in M minutes (issue 19); see planning.best in the rig description")
    p.add_argument("--operator-seconds", type=float,
                   help="--minutes: the operator's time per placement change (default planning.best.operator_s, 60)")
    p.add_argument("--boards", help="--minutes: comma-separated subset of the rig's boards: (default every board)")
    p.add_argument("--corner-sigma-px", type=float, default=None,
                   help="assumed corner noise, px per coordinate (default the rig's planning.corner_sigma_px, "
                        "else %g)" % accuracy.DEFAULT_CORNER_SIGMA_PX)
    p.add_argument("--cameras", help="comma-separated subset of the rig's cameras")
    p.add_argument("--compare", action="store_true", help="also predict the paper and coverage plans")
    p.add_argument("--no-advice", action="store_true", help="do not look for what would meet an unreachable target")
    p.add_argument("--output", help="plan file to write (for sequencer --plan-file)")
    p.add_argument("--predicted", help="predicted.yaml to write (for the report)")
    p.add_argument("--quiet", action="store_true", help="no per-pose lines")
    return p


def main(argv=None, prog="rosrun sweep_planner plan_sweep"):
    a = build_parser(prog).parse_args(argv)
    try:
        rig = load_rig(a.rig)
        cams = [c for c in a.cameras.split(",") if c] if a.cameras else None
        a.corner_sigma_px = accuracy.corner_sigma(rig, a.corner_sigma_px)
        if a.minutes is not None:
            return main_best(a, rig, cams)
        for x in (a.target_rotation_arcsec, a.target_translation_mm):
            if x is not None and not x > 0:
                raise PlanningError("targets must be > 0")
        if a.max_poses is not None and a.max_poses < 1:
            raise PlanningError("--max-poses must be >= 1")
        ap = accuracy.plan_for_accuracy(rig, a.target_rotation_arcsec, a.target_translation_mm, a.max_poses,
                                        a.corner_sigma_px, cams, with_advice=not a.no_advice,
                                        log=lambda s: print(s, file=sys.stderr))
    except (ConfigError, PlanningError) as e:
        print("plan_sweep: error: %s" % e, file=sys.stderr)
        return 2
    except accuracy.PredictorError as e:
        print("plan_sweep: %s" % e, file=sys.stderr)
        return 3
    text = format_plan(ap.plan, rig)
    if a.quiet:
        text = "\n".join(l for l in text.split("\n") if not l.startswith("  "))
    print(text)
    print(accuracy.format_prediction(ap.prediction, a.corner_sigma_px))
    for m in ap.messages:
        print(m)
    if a.compare:
        for kind in ("paper", "coverage"):
            try:
                pl = make_plan(rig, kind, cams)
                pr = accuracy.predict_plan(rig, pl, a.corner_sigma_px, cams)
                r, t = accuracy._worst(pr)
                print("%s plan (%d poses): predicted %.1f arcsec, %.3f mm (worst axis)" % (kind, len(pl.poses()), r, t))
            except (PlanningError, accuracy.PredictorError) as e:
                print("%s plan: %s" % (kind, e))
    if a.output:
        accuracy.write_plan_file(a.output, rig, ap.plan, ap.prediction, a.corner_sigma_px, ap.messages)
        print("plan written to %s" % a.output)
    if a.predicted:
        accuracy.write_predicted(a.predicted, rig, ap.plan, ap.prediction, a.corner_sigma_px, ap.target)
        print("prediction written to %s" % a.predicted)
    has_target = bool(a.target_rotation_arcsec or a.target_translation_mm)
    return 0 if (ap.met or not has_target) else 1


def select_boards(rig, names):
    """The rig's boards named in a comma-separated list (None: every board); PlanningError naming
    the unknown one."""
    from . import budget
    have = budget.boards_of(rig)
    if not names:
        return have
    out = []
    for n in (x for x in names.split(",") if x):
        b = next((q for q in have if q.name == n), None)
        if b is None:
            raise PlanningError("--boards: no board %r in %s (boards: %s)" % (n, rig.source, ", ".join(q.name for q in have)))
        out.append(b)
    return out


def main_best(a, rig, cams):
    """plan_sweep --minutes M: the best plan within the time budget."""
    from . import budget
    if not a.minutes > 0:
        raise PlanningError("--minutes must be > 0")
    bp = budget.plan_best(rig, a.minutes, select_boards(rig, a.boards), a.corner_sigma_px, cams, a.operator_seconds,
                          log=(lambda s: print(s, file=sys.stderr)) if not a.quiet else None)
    r = budget.rig_with(rig, bp.placements)
    text = format_plan(bp.plan, r)
    if a.quiet:
        text = "\n".join(l for l in text.split("\n") if not l.startswith("  "))
    print(text)
    print(budget.format_best(bp, rig))
    if a.output:
        accuracy.write_plan_file(a.output, r, bp.plan, bp.prediction, a.corner_sigma_px, bp.messages,
                                 placements=bp.placements)
        print("plan written to %s" % a.output)
    if a.predicted:
        accuracy.write_predicted(a.predicted, r, bp.plan, bp.prediction, a.corner_sigma_px,
                                 {"minutes": a.minutes}, extra=budget.predicted_extra(bp))
        print("prediction written to %s" % a.predicted)
    return 0
