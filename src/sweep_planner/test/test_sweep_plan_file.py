"""A continuous plan's plan file (issue 32): accuracy.write_plan_file / load_plan_file round-trip
Plan.rows (the sequencer's --plan-file), and a bad row is refused naming the file, the row and the
field. ROS-free; the installed package."""
import math
import os

import pytest

from sweep_planner import accuracy
from sweep_planner.planning import Plan, PlanningError, Segment, SweepRow
from sweep_planner.rig import load_rig

RIG = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "config", "rig_nominal.yaml"))
D = math.radians


def plan_of_rows():
    rows = [SweepRow(0, "board0", "cam0", "outer", (D(-3.0), D(-1.5)), (D(1.0), D(-1.5)), D(2.0), D(0.5)),
            SweepRow(1, "board0", "cam1", "inner", (D(-25.3), D(2.0)), (D(-25.3), D(-2.0)), D(1.25), D(0.4),
                     ("cam1", "cam0"))]
    return Plan("continuous", [Segment("board0", "", [])], {}, rows)


def test_rows_round_trip_with_their_keys_and_the_digest(tmp_path):
    plan = plan_of_rows()
    path = accuracy.write_plan_file(str(tmp_path / "plan.yaml"), load_rig(RIG), plan)
    back = accuracy.load_plan_file(path, load_rig(RIG))
    assert back.kind == "continuous" and back.continuous
    # its poses are the rows' expected exposures, made again from the rows
    assert back.poses() and set(p.camera for p in back.poses()) <= set(c for r in back.rows for c in r.wanted)
    assert [s.name for s in back.segments] == ["board0"]
    assert [r.key for r in back.rows] == [r.key for r in plan.rows] and back.digest() == plan.digest()
    for a, b in zip(back.rows, plan.rows):
        assert (a.index, a.segment, a.camera, a.axis, a.wanted) == (b.index, b.segment, b.camera, b.axis, b.wanted)
        for x, y in ((a.start, b.start), (a.end, b.end), (a.approach, b.approach), (a.depart, b.depart)):
            assert x == pytest.approx(y, abs=1e-12)
        assert a.speed == pytest.approx(b.speed, rel=1e-12) and a.run_up == pytest.approx(b.run_up, rel=1e-12)


@pytest.mark.parametrize("change,needle", [
    (lambda r: r.update(axis="tilt"), "rows[0]: axis 'tilt'"),
    (lambda r: r.update(camera="cam9"), "rows[0]: camera 'cam9' is not in"),
    (lambda r: r.update(end_inner_deg=0.0), "rows[0]: a row moves along its axis (outer) only"),
    (lambda r: r.update(speed_deg_s=0.0), "rows[0]: speed_deg_s must be > 0"),
    (lambda r: r.update(start_outer_deg=-89.8), "rows[0]: the approach (start - run-up) outer -90.300°"),
    (lambda r: r.pop("speed_deg_s"), "rows[0]: expected segment, camera, axis"),
])
def test_a_bad_row_is_refused_naming_it(tmp_path, change, needle):
    import yaml
    path = accuracy.write_plan_file(str(tmp_path / "plan.yaml"), load_rig(RIG), plan_of_rows())
    doc = yaml.safe_load(open(path))
    change(doc["rows"][0])
    with open(path, "w") as f:
        yaml.safe_dump(doc, f)
    with pytest.raises(PlanningError) as e:
        accuracy.load_plan_file(path, load_rig(RIG))
    assert needle in str(e.value) and "plan.yaml" in str(e.value)


def test_a_pose_a_rounding_beyond_a_soft_limit_is_put_on_it(tmp_path):
    """A lattice pose on a soft limit comes out of the arithmetic a rounding beyond it (20 x 3 deg is
    60.00000000000001 deg), which the driver refuses (strictly: no motion). The planner's lattice and
    the plan file's reader put such a pose on the limit; a pose truly beyond it is still refused.
    (Found on `sim_rig.py --plan best --minutes 10`: pose 111 of 190 at inner +60 deg refused.)"""
    from sweep_planner import planning
    rig = load_rig(RIG)
    hi = rig.inner_limits[1]
    path = tmp_path / "plan.yaml"
    path.write_text("kind: file\nposes:\n- {segment: board0, camera: cam0, outer_deg: -48.0, "
                    "inner_deg: 60.00000000000001}\n")
    plan = accuracy.load_plan_file(str(path), rig)
    inner = plan.poses()[0].inner
    assert math.radians(60.00000000000001) > hi  # the rounding the driver refuses
    assert inner <= hi and inner == pytest.approx(hi, abs=1e-12)
    path.write_text("kind: file\nposes:\n- {segment: board0, camera: cam0, outer_deg: -48.0, inner_deg: 60.001}\n")
    with pytest.raises(PlanningError, match="beyond the soft limits"):
        accuracy.load_plan_file(str(path), rig)
    # The lattice: a limit a rounding below a lattice pose.
    import copy
    r = copy.copy(rig)
    cam, pl = sorted(rig.cameras)[0], rig.placements[0]
    bc, ac = planning.centred_pose(rig, cam, pl)
    r.inner_limits = (rig.inner_limits[0], ac + 2 * rig.step - 1e-12)
    cands = planning._lattice_candidates(r, cam, pl)
    assert any(j == 2 for (_, j, _, _) in cands)  # the pose on the limit is kept ...
    assert all(a <= r.inner_limits[1] for (_, _, _, a) in cands)  # ... on it, not beyond
