"""Planning the sweep for accuracy (issue 9): the predictor through the planner and plan_sweep's
main, in-process. ROS-free (no roscore); the installed package and the core's binding
turntable_calibration_py (the predictor in-process): `source install/setup.bash` first. The sequencer's
dry run and plan files through the sequencer: test/test_planned_sweep.py; the
report's predicted-against-obtained table: calibration_report's test_predicted.py."""
import os

import pytest

from sweep_planner import accuracy, plan_sweep
from sweep_planner.planning import make_plan
from sweep_planner.rig import load_rig

RIG = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "config", "rig_nominal.yaml"))


@pytest.fixture(scope="module")
def rig():
    import turntable_calibration_py  # noqa: F401  fails loudly (no skip) when the binding is not built and sourced
    return load_rig(RIG)


@pytest.fixture(scope="module")
def paper_pred(rig):
    return accuracy.predict_plan(rig, make_plan(rig, "paper"))


def run_main(capsys, *args):
    """plan_sweep's main in this process: (exit status, stdout, stderr)."""
    try:
        code = plan_sweep.main(list(args))
    except SystemExit as e:  # argparse
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_paper_prediction_is_the_known_weak_grid(rig, paper_pred):
    # Issue 4's independent estimate for the paper's 4x4 grid at 0.05 px: ~85 arcsec and ~1.4 mm.
    r, t = accuracy._worst(paper_pred)
    assert paper_pred["usable"]
    assert 40 < r < 130 and 0.8 < t < 2.2, (r, t)


def test_coverage_plan_predicts_at_least_three_times_better(rig, paper_pred):
    cov = accuracy.predict_plan(rig, make_plan(rig, "coverage"), method="information")
    (rp, tp), (rc, tc) = accuracy._worst(paper_pred), accuracy._worst(cov)
    assert rc * 3 < rp and tc * 3 < tp, (rp, tp, rc, tc)


def test_planner_meets_a_reachable_target_with_fewer_poses(rig, paper_pred):
    rp, tp = accuracy._worst(paper_pred)
    tr, tt = rp / 3.0, tp / 3.0  # three times better than the paper
    ap = accuracy.plan_for_accuracy(rig, tr, tt, with_advice=False)
    assert ap.met and ap.reachable
    r, t = accuracy._worst(ap.prediction)  # the core's covariance on the chosen grid
    assert r <= tr * 1.01 and t <= tt * 1.01, (r, t, tr, tt)
    n = len(ap.plan.poses())
    assert n < len(make_plan(rig, "coverage").poses()) / 2, n
    assert all(rig.outer_limits[0] <= p.outer <= rig.outer_limits[1] for p in ap.plan.poses())
    assert set(p.camera for p in ap.plan.poses()) == set(rig.cameras)
    assert "met with %d poses" % n in ap.messages[0]


def test_budget_gives_best_accuracy_within_it(rig, paper_pred):
    ap = accuracy.plan_for_accuracy(rig, max_poses=32)
    assert len(ap.plan.poses()) == 32
    r, t = accuracy._worst(ap.prediction)
    rp, tp = accuracy._worst(paper_pred)
    assert r < rp / 2 and t < tp / 2, "with the paper's 32 poses the planned grid should beat it well"


def test_unreachable_target_is_reported_with_a_quantified_suggestion(capsys):
    # at the corner noise this test was written for (0.05 px; the rig's planning.corner_sigma_px is 0.02)
    code, out, err = run_main(capsys, "--rig", RIG, "--target-rotation-arcsec", "10",
                              "--target-translation-mm", "0.1", "--quiet", "--corner-sigma-px", "0.05")
    assert code == 1, out + err
    assert "CANNOT be met with the board at 0.90 m" in out, out
    assert "what would meet it" in out
    # at least one suggestion that meets it, with the number of poses it needs
    assert any("target is met with" in line and ("second board" in line or "closer board" in line)
               for line in out.splitlines()), out
