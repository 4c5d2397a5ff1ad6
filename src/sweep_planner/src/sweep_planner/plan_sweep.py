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
from .plan_choice import plan_from_options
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
    p.add_argument("--mode", choices=("stop-and-go", "continuous", "auto"), default="auto",
                   help="--minutes: stop-and-go, continuous (the same placements' lattices swept at constant speed, "
                        "planning.continuous), or auto (default): both predicted, the better taken")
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
    a.plan = "best" if a.minutes is not None else "planned"  # the plan options' names (plan_choice)
    log = (lambda s: print(s, file=sys.stderr)) if not (a.quiet and a.plan == "best") else None
    try:
        rig = load_rig(a.rig)
        cams = [c for c in a.cameras.split(",") if c] if a.cameras else None
        chosen = plan_from_options(rig, a, cams, log=log, with_advice=not a.no_advice)
    except (ConfigError, PlanningError) as e:
        print("plan_sweep: error: %s" % e, file=sys.stderr)
        return 2
    except accuracy.PredictorError as e:
        print("plan_sweep: %s" % e, file=sys.stderr)
        return 3
    a.corner_sigma_px = chosen.corner_sigma_px
    if chosen.best is not None:
        return main_best(a, chosen)
    ap = chosen.accuracy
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
    if not ap.prediction.get("usable"):
        print("plan_sweep: the plan cannot be predicted: %s" % "; ".join(ap.prediction.get("errors") or ["not usable"]),
              file=sys.stderr)
        return 3
    has_target = bool(a.target_rotation_arcsec or a.target_translation_mm)
    return 0 if (ap.met or not has_target) else 1


def main_best(a, chosen):
    """plan_sweep --minutes M: the best plan within the time budget (chosen: plan_choice's)."""
    from . import budget
    from . import continuous
    bp, r = chosen.best, chosen.rig
    text = continuous.format_continuous(r, bp.plan) if bp.plan.continuous else format_plan(bp.plan, r)
    if a.quiet:
        text = "\n".join(l for l in text.split("\n") if not l.startswith("  "))
    print(text)
    print("\n".join(chosen.messages))
    if a.output:
        accuracy.write_plan_file(a.output, r, bp.plan, bp.prediction, a.corner_sigma_px, bp.messages,
                                 placements=bp.placements)
        print("plan written to %s" % a.output)
    if a.predicted:
        accuracy.write_predicted(a.predicted, r, bp.plan, bp.prediction, a.corner_sigma_px,
                                 {"minutes": a.minutes}, extra=budget.predicted_extra(bp))
        print("prediction written to %s" % a.predicted)
    if not bp.prediction.get("usable"):
        print("plan_sweep: the plan cannot be predicted: %s" % "; ".join(bp.prediction.get("errors") or ["not usable"]),
              file=sys.stderr)
        return 3
    return 0
