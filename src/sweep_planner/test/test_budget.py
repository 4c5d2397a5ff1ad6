"""The best plan within a time budget (issue 19, sweep_planner.budget, plan_sweep --minutes), in-process.
ROS-free; the installed package and the core's binding (`source install/setup.bash` first). The
sequencer's --plan best and its resume: test/test_best_plan.py."""
import copy
import math
import os

import numpy as np
import pytest
import yaml

from sweep_planner import accuracy, budget, plan_sweep
from sweep_planner.planning import PlanningError, board_view, within_limits
from sweep_planner.rig import ConfigError, load_rig, parse_rig

RIG = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "config", "rig_nominal.yaml"))


def small_rig(distances=(0.5, 0.9)):
    """The nominal rig with a short search (in front of cam0 only, two placements at most): seconds."""
    import turntable_calibration_py  # noqa: F401  fails loudly (no skip) when the binding is not built and sourced
    rig = load_rig(RIG)
    rig.best = dict(rig.best, distances_m=list(distances), facing=["cam0"], max_placements=2)
    return rig


def checker(rig):
    return [b for b in budget.boards_of(rig) if b.name == "checker_9x6"]


@pytest.fixture(scope="module")
def best3():
    """Both boards (the checkerboard and the A0 ChArUco, seen in part) at 0.9 m, 3 minutes."""
    rig = small_rig(distances=(0.9,))
    return rig, budget.plan_best(rig, 3.0)


def test_plan_fits_the_budget_within_the_soft_limits_and_every_pose_sees_a_board(best3):
    rig, bp = best3
    poses = bp.plan.poses()
    assert len(poses) >= 12
    t, op = budget.plan_seconds(budget.rig_with(rig, bp.placements), bp.plan)
    assert t + op <= 180.0 and abs(t - bp.trial.turntable_s) < 1e-6
    assert op == 60.0 * (len(bp.plan.segments) - 1)
    by_name = {p.name: p for p in bp.placements}
    for p in poses:
        assert within_limits(rig, p.outer, p.inner), p.key
        pl = by_name[p.segment]
        full = not pl.board.partial
        v = board_view(rig, p.camera, pl, p.outer, p.inner, full_board=full, min_corners=rig.best["min_corners"])
        assert v.visible, (p.key, v.reason)
        assert len(v.pixels) >= rig.best["min_corners"]
    # the core's prediction of this very plan: every camera pair, the lens over the frame
    pairs = bp.prediction["camera_to_camera"]
    assert bp.prediction["usable"] and len(pairs) == 1 and all(v > 0 for v in pairs[0]["rotation_sigma_arcsec"])
    assert all(c["projection_sigma_max_px"] > 0 for c in bp.prediction["cameras"])
    assert any("limited by" in m for m in bp.messages)


def test_soft_limits_are_respected_when_narrowed():
    rig = small_rig()
    rig.outer_limits = (math.radians(-40.0), math.radians(10.0))
    rig.inner_limits = (math.radians(-5.0), math.radians(5.0))
    bp = budget.plan_best(rig, 2.0, checker(rig))
    assert all(within_limits(rig, p.outer, p.inner) for p in bp.plan.poses())
    assert max(math.degrees(p.outer) for p in bp.plan.poses()) <= 10.0 + 1e-9


def test_more_time_predicts_better_and_the_operator_time_counts():
    rig = small_rig()
    short, long_ = budget.plan_best(rig, 1.5, checker(rig)), budget.plan_best(rig, 3.0, checker(rig))
    w = lambda bp: accuracy._worst(bp.prediction)[0]
    assert w(long_) < w(short)
    slow = budget.plan_best(rig, 3.0, checker(rig), operator_s=170.0)  # a change costs nearly all the time left
    assert len(slow.plan.segments) == 1 and slow.trial.operator_s == 0.0


def test_budget_too_small_is_refused_in_words():
    rig = small_rig()
    with pytest.raises(PlanningError, match="no plan fits in 0.1 minutes"):
        budget.plan_best(rig, 0.1, checker(rig))
    with pytest.raises(PlanningError, match="--minutes"):
        budget.plan_best(rig, 0, checker(rig))


def test_rig_boards_are_validated_with_the_key():
    doc = yaml.safe_load(open(RIG))
    bad = copy.deepcopy(doc)
    bad["boards"][1]["marker_size"] = "big"
    with pytest.raises(ConfigError, match=r"boards\[1\]\.marker_size"):
        parse_rig(bad, "rig.yaml")
    bad = copy.deepcopy(doc)
    bad["board"]["placements"][0]["board"] = "nope"
    with pytest.raises(ConfigError, match=r"board\.placements\[0\]\.board: no board 'nope'"):
        parse_rig(bad, "rig.yaml")
    bad = copy.deepcopy(doc)
    bad["planning"]["best"]["facing"] = ["cam7"]
    with pytest.raises(ConfigError, match=r"planning\.best\.facing"):
        parse_rig(bad, "rig.yaml")


def test_plan_sweep_minutes_prints_and_writes_a_plan_file(tmp_path, capsys):
    rig_file = tmp_path / "rig.yaml"
    doc = yaml.safe_load(open(RIG))
    doc["planning"]["best"].update(distances_m=[0.9], facing=["cam0"], max_placements=1)
    rig_file.write_text(yaml.safe_dump(doc))
    out = str(tmp_path / "best.yaml")
    code = plan_sweep.main(["--rig", str(rig_file), "--minutes", "2", "--boards", "checker_9x6", "--quiet",
                            "--mode", "stop-and-go", "--output", out, "--predicted", str(tmp_path / "predicted.yaml")])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "best plan for 2.0 minutes: 1 placement(s)" in text and "operator: put the board checker_9x6" in text
    assert "cam0 -> cam1: rotation (" in text and "lens model over the whole frame" in text
    assert "time: turntable" in text
    f = yaml.safe_load(open(out))
    assert f["placements"][0]["name"] == "checker_9x6_cam0_90cm" and f["placements"][0]["board"]["name"] == "checker_9x6"
    assert {p["segment"] for p in f["poses"]} == {"checker_9x6_cam0_90cm"}
    # the plan file brings its placements: the sequencer's --plan-file takes it with the plain rig
    r = load_rig(str(rig_file))
    plan = accuracy.load_plan_file(out, r)
    assert [p.key for p in plan.poses()] == [
        "%s/%s/%+.4f/%+.4f" % (p["segment"], p["camera"], p["outer_deg"], p["inner_deg"]) for p in f["poses"]]
    assert r.placements[0].name == "checker_9x6_cam0_90cm"
    pred = yaml.safe_load(open(str(tmp_path / "predicted.yaml")))
    assert pred["budget"]["minutes"] == 2.0 and pred["corner_sigma_px"] == 0.02
    assert capsys is not None
    code = plan_sweep.main(["--rig", str(rig_file), "--minutes", "2", "--boards", "nope"])
    assert code == 2 and "no board 'nope'" in capsys.readouterr().err


def test_placement_in_front_puts_the_board_centre_on_the_optical_axis():
    rig = small_rig()
    b = budget.boards_of(rig)[1]
    pl = budget.placement_in_front(rig, b, "cam1", 0.7)
    T_cb = np.linalg.inv(rig.cameras["cam1"].T_platform_camera) @ pl.T_base_board
    c = T_cb[:3, :3] @ b.centre() + T_cb[:3, 3]
    assert np.allclose(c, [0.0, 0.0, 0.7], atol=1e-9)
