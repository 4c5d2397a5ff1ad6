"""The sequencer's plan options, defined once.

The sequencer's parser adds them from here, and so do the entry points that start the sequencer
(scripts/sim_rig.py, scripts/real_rig.py, and config/real_rig.yaml's `plan:` key through
parse_plan_options): every plan the sequencer takes, with the same option names, reaches them
without a second list. A plan option added here is taken and forwarded by all of them.

    add_plan_arguments(parser)        # --plan, --plan-file, --target-*, --max-poses, --calibration,
                                      # --false-alarm-rate, --corner-sigma-px, --minutes,
                                      # --operator-seconds, --boards, --mode,
                                      # --continuous-lattice
    plan_argv(args)                   # the sequencer arguments that give that plan
    parse_plan_options("planned --max-poses 32", where="real_rig.yaml: plan")
"""
import argparse
import shlex

from sweep_planner.accuracy import DEFAULT_CORNER_SIGMA_PX

PLANS = ("paper", "coverage", "planned", "verify", "best", "continuous")
MODES = ("stop-and-go", "continuous", "auto")
LATTICES = ("paper", "coverage")
DEFAULT_PLAN = "paper"


class PlanOptionsError(ValueError):
    """Plan options that the sequencer would refuse (unknown option, bad value); the message says where."""


def add_plan_arguments(p, defaults=True):
    """Add the plan options to the argparse parser p and return their actions. With defaults=False every
    option defaults to None (not given), so a caller can tell what was given and leave the rest to the
    sequencer's defaults."""
    d = (lambda v: v) if defaults else (lambda v: None)
    return [
        p.add_argument("--plan", choices=PLANS, default=d(DEFAULT_PLAN),
                       help="paper: 4x4 poses per camera at the step (default); coverage: the lattice "
                            "that brings the board to every part of each image; planned: the fewest poses "
                            "that reach --target-rotation-arcsec / --target-translation-mm (or the best "
                            "within --max-poses), from the predicted uncertainty; verify: a few poses per "
                            "camera to re-verify --calibration FILE (minimum detectable change printed first); "
                            "best: the best camera-to-camera accuracy within --minutes M (placements of the rig's "
                            "boards, poses and order, turntable and operator time counted); continuous: the "
                            "lattice of --continuous-lattice (paper or coverage) swept at constant speed while the "
                            "cameras stream (rows, serpentine; the rig description's planning.continuous)"),
        p.add_argument("--plan-file",
                       help="take the poses from this plan file (plan_sweep --output) instead of --plan"),
        p.add_argument("--target-rotation-arcsec", type=float,
                       help="--plan planned: camera-to-camera rotation 1-sigma per axis to reach"),
        p.add_argument("--target-translation-mm", type=float,
                       help="--plan planned: camera-to-camera translation 1-sigma per axis to reach"),
        p.add_argument("--max-poses", type=int, help="--plan planned: pose budget"),
        p.add_argument("--calibration", help="--plan verify: the calibration.yaml to verify"),
        p.add_argument("--false-alarm-rate", type=float, default=d(0.01),
                       help="--plan verify: the verification test's false-alarm rate (default 0.01)"),
        p.add_argument("--corner-sigma-px", type=float, default=None,
                       help="assumed corner noise for the predicted sigmas (default: the rig description's "
                            "planning.corner_sigma_px, the detection's measured noise; else %g px)"
                            % DEFAULT_CORNER_SIGMA_PX),
        p.add_argument("--minutes", type=float,
                       help="--plan best: the time budget, minutes of turntable and operator time"),
        p.add_argument("--operator-seconds", type=float,
                       help="--plan best: the operator's time per placement change (default the rig's "
                            "planning.best.operator_s, 60 s)"),
        p.add_argument("--boards",
                       help="--plan best: comma-separated subset of the rig description's boards (default all)"),
        p.add_argument("--mode", choices=MODES,
                       help="--plan best: stop-and-go, continuous, or auto (default): the one predicted better "
                            "within --minutes"),
        p.add_argument("--continuous-lattice", choices=LATTICES,
                       help="--plan continuous: the stop-and-go lattice whose rows are swept (default the rig "
                            "description's planning.continuous.lattice, paper)"),
    ]


def _actions():
    return add_plan_arguments(argparse.ArgumentParser(add_help=False), defaults=False)


def plan_argv(args):
    """The sequencer's arguments for the plan options held in args (a namespace parsed with
    add_plan_arguments): every option whose value is set, in the order they are defined; --plan not
    with --plan-file (the file's poses replace the named plan)."""
    out = []
    for a in _actions():
        v = getattr(args, a.dest, None)
        if v is None or v is False or (a.dest == "plan" and getattr(args, "plan_file", None)):
            continue
        out += [a.option_strings[0]] if v is True else [a.option_strings[0], str(v)]
    return out


def given(args):
    """True when any plan option holds a value (for a namespace parsed with defaults=False)."""
    return any(getattr(args, a.dest, None) is not None for a in _actions())


def describe(args):
    """A short name of the plan in args for printouts: 'paper', 'planned --max-poses 32', 'plan file F'
    (options left at their defaults are not named)."""
    if getattr(args, "plan_file", None):
        return "plan file %s" % args.plan_file
    words = [getattr(args, "plan", None) or DEFAULT_PLAN]
    for a in add_plan_arguments(argparse.ArgumentParser(add_help=False)):
        v = getattr(args, a.dest, None)
        if a.dest not in ("plan", "plan_file") and v is not None and v != a.default:
            words += [a.option_strings[0], str(v)]
    return " ".join(words)


class _Parser(argparse.ArgumentParser):
    def __init__(self, where):
        super().__init__(prog=where, add_help=False, allow_abbrev=False)
        self.where = where

    def error(self, message):
        raise PlanOptionsError("%s: %s" % (self.where, message))


def parse_plan_options(spec, where="plan"):
    """The plan options of a configuration value: a string written as on the sequencer's command line,
    whose first word may be the plan's name ("coverage", "planned --max-poses 32",
    "--plan-file my_plan.yaml"), or a list of such words. Returns the namespace (options not given are
    None); raises PlanOptionsError naming `where`."""
    if isinstance(spec, str):
        try:
            words = shlex.split(spec)
        except ValueError as e:
            raise PlanOptionsError("%s: %s" % (where, e))
    elif isinstance(spec, list) and all(isinstance(w, (str, int, float)) for w in spec):
        words = [str(w) for w in spec]
    else:
        raise PlanOptionsError("%s: expected the plan options as a string (e.g. \"planned --max-poses 32\"), "
                               "got %r" % (where, spec))
    if not words:
        raise PlanOptionsError("%s: empty; give a plan (%s) or --plan-file FILE" % (where, ", ".join(PLANS)))
    if not words[0].startswith("-"):
        words = ["--plan"] + words
    p = _Parser(where)
    add_plan_arguments(p, defaults=False)
    return p.parse_args(words)
