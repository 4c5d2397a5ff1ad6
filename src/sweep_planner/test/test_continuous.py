"""The continuous sweep (issue 32, sweep_planner.continuous): its rows, its speed, its plan file, its
prediction with the moving pairing's correlated angle errors, and plan_sweep --minutes choosing a
mode. ROS-free; the installed package and the core's binding (`source install/setup.bash` first)."""
import copy
import math

import numpy as np
import os

import pytest

from sweep_planner import accuracy, budget, continuous, plan_choice, plan_sweep
from sweep_planner.planning import PlanningError, make_plan
from sweep_planner.rig import ConfigError, load_rig, parse_rig

RIG = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "config", "rig_nominal.yaml"))


@pytest.fixture(scope="module")
def rig():
    import turntable_calibration_py  # noqa: F401  fails loudly (no skip) when the binding is not built and sourced
    return load_rig(RIG)


def with_continuous(rig, **kw):
    r = copy.deepcopy(rig)
    r.continuous = dict(r.continuous, **kw)
    return r


def test_rows_sweep_the_paper_lattice_serpentine_with_the_run_up_outside(rig):
    plan = continuous.make_continuous_plan(rig, "paper")
    paper = make_plan(rig, "paper")
    assert plan.kind == "continuous" and plan.continuous
    st = continuous.settings(rig)
    for cam in rig.cameras:
        rows = [r for r in plan.rows if r.camera == cam]
        block = [p for p in paper.poses() if p.camera == cam]
        inners = sorted(set(round(p.inner, 9) for p in block))
        assert sorted(round(r.start[1], 9) for r in rows) == inners      # one row per inner lattice step
        lo, hi = min(p.outer for p in block), max(p.outer for p in block)
        for r in rows:
            assert r.axis == "outer" and r.start[1] == r.end[1] and r.wanted == (cam,)
            assert sorted((r.start[0], r.end[0])) == pytest.approx([lo, hi])  # the span covers the block's extent
            # run-up and run-out outside the span: the acceleration's distance and the fit window's
            assert r.run_up >= r.speed ** 2 / (2 * st["acceleration"]) + r.speed * 0.5 * st["moving_window_s"]
            assert not (lo - 1e-9 <= r.approach[0] <= hi + 1e-9) and not (lo - 1e-9 <= r.depart[0] <= hi + 1e-9)
        dirs = [math.copysign(1.0, r.end[0] - r.start[0]) for r in rows]
        assert all(a == -b for a, b in zip(dirs, dirs[1:]))                # serpentine: every row the other way
        assert sorted(dirs) == [-1.0, -1.0, 1.0, 1.0]                      # the lattice seen turning both ways
        # consecutive rows of a block step the inner axis once: the next row starts where the last ended
        for a, b in zip(rows, rows[1:]):
            assert a.depart[0] == pytest.approx(b.approach[0])
    # the expected exposures: one every 1 / frame_rate along each useful span, the row's camera
    for r in plan.rows:
        frames = [p for p in plan.poses() if p.grid[0] == r.index]
        assert len(frames) == int(math.floor(r.seconds_useful() * st["frame_rate_hz"] + 1e-9)) + 1
        assert all(p.camera == r.camera for p in frames)
        steps = [abs(b.outer - a.outer) for a, b in zip(frames, frames[1:])]
        assert steps == pytest.approx([r.speed / st["frame_rate_hz"]] * len(steps))
    times = continuous.frame_times(rig, plan)
    assert len(times) == len(plan.poses()) and all(b > a for a, b in zip(times, times[1:]))
    assert continuous.continuous_seconds(rig, plan) > times[-1]


def test_speed_is_limited_by_the_blur_or_by_the_max_velocity(rig):
    fast = continuous.make_continuous_plan(rig, "paper")
    for sc in fast.speeds.values():  # 2 ms at ~1300 px/rad: the blur allows ~21°/s, the axis 10°/s
        assert sc.limit == "max velocity"
        assert sc.speed == pytest.approx(math.radians(rig.best["max_velocity_deg_s"]))
        assert sc.blur_px < 1.0
        f = rig.cameras["cam0"].f_px
        assert 0.9 * f < sc.px_per_rad < 1.5 * f   # about f near the image centre, more towards the border
    r = with_continuous(rig, max_blur_px=0.2)
    slow = continuous.make_continuous_plan(r, "paper")
    for (seg, cam), sc in slow.speeds.items():
        assert sc.limit == "blur" and sc.blur_px == pytest.approx(0.2)
        assert sc.speed == pytest.approx(0.2 / (sc.px_per_rad * r.continuous["exposure_s"]))
        assert all(row.speed == pytest.approx(sc.speed) for row in slow.rows if row.camera == cam)
    assert "limited by blur" in continuous.format_continuous(r, slow)
    assert continuous.continuous_seconds(r, slow) > continuous.continuous_seconds(rig, fast)


def test_rig_keys_are_validated(rig):
    import yaml
    with open(RIG) as f:
        doc = yaml.safe_load(f)
    doc["planning"]["continuous"] = {"frame_rate_hz": 0}
    with pytest.raises(ConfigError, match="planning.continuous.frame_rate_hz"):
        parse_rig(doc, "r.yaml")
    doc["planning"]["continuous"] = {"lattice": "grid"}
    with pytest.raises(ConfigError, match="planning.continuous.lattice"):
        parse_rig(doc, "r.yaml")
    doc["planning"]["continuous"] = {"frame_ratehz": 30}
    with pytest.raises(ConfigError, match="frame_ratehz"):
        parse_rig(doc, "r.yaml")


def test_plan_file_round_trips_the_rows(rig, tmp_path):
    chosen = plan_choice.plan_from_options(rig, type("O", (), {"plan": "continuous"})())
    plan = chosen.plan
    path = str(tmp_path / "sweep.yaml")
    accuracy.write_plan_file(path, rig, plan)
    back = accuracy.load_plan_file(path, copy.copy(rig))
    assert back.continuous and back.kind == "continuous"
    assert [r.key for r in back.rows] == [r.key for r in plan.rows]  # the file keeps degrees: equal to rounding
    for a, b in zip(back.rows, plan.rows):
        assert np.allclose(a.start + a.end + (a.speed, a.run_up), b.start + b.end + (b.speed, b.run_up), atol=1e-12)
    assert back.digest() == plan.digest() and len(back.poses()) == len(plan.poses())
    # a row beyond the soft limits is refused, naming it
    import yaml
    with open(path) as f:
        doc = yaml.safe_load(f)
    doc["rows"][2]["run_up_deg"] = 600.0
    with open(path, "w") as f:
        yaml.safe_dump(doc, f)
    with pytest.raises(PlanningError, match=r"rows\[2\].*soft limits"):
        accuracy.load_plan_file(path, copy.copy(rig))


def _encoder_variance(rig, frame_rate):
    """The worst camera-to-camera rotation variance of the paper lattice swept at 2°/s, corners nearly
    exact (the angles' noise all that is left)."""
    r = with_continuous(rig, frame_rate_hz=frame_rate)
    r.best = dict(r.best, max_velocity_deg_s=2.0)
    plan = continuous.make_continuous_plan(r, "paper")
    pred = accuracy.predict_plan(r, plan, corner_sigma_px=1e-4)
    assert pred["usable"], pred["errors"]
    return accuracy._worst(pred)[0] ** 2, len(plan.poses())


def test_overlapping_windows_make_the_angle_errors_correlated(rig):
    # 30 -> 60 Hz: the windows of consecutive images (0.2 s) overlap, the joint states they share are
    # the same: the angle-noise variance must not halve as with independent errors.
    v30, n30 = _encoder_variance(rig, 30.0)
    v60, n60 = _encoder_variance(rig, 60.0)
    assert n60 > 1.9 * n30
    assert v60 / v30 > 0.8, (v30, v60)
    # 1 -> 2 Hz: windows 0.5 s apart share nothing: twice the images, half the variance
    v1, n1 = _encoder_variance(rig, 1.0)
    v2, n2 = _encoder_variance(rig, 2.0)
    assert n2 > 1.8 * n1
    assert 0.4 < v2 / v1 < 0.65, (v1, v2)


def test_the_live_nodes_detection_rate_thins_the_frames_evenly(rig):
    plan = continuous.make_continuous_plan(rig, "paper")
    allf = continuous.used_frames(rig, plan)
    r = with_continuous(rig, detect_fps=10.0)  # a third of 30 Hz
    thin = continuous.used_frames(r, plan)
    assert len(allf) == len(plan.poses())
    assert abs(len(thin) - len(allf) / 3.0) <= len(plan.rows)
    row0 = [p.grid[1] for p, _ in thin if p.grid[0] == 0]
    assert set(b - a for a, b in zip(row0, row0[1:])) == {3}
    full, part = accuracy.predict_plan(rig, plan, 0.02), accuracy.predict_plan(r, plan, 0.02)
    assert part["num_images"] == len(thin) and full["num_images"] == len(allf)
    assert accuracy._worst(part)[0] > accuracy._worst(full)[0]


def test_continuous_paper_beats_stop_and_go_per_minute(rig):
    plan = continuous.make_continuous_plan(rig, "paper")
    s = continuous.summary(rig, plan)
    paper = make_plan(rig, "paper")
    t_stop = budget.plan_seconds(rig, paper)[0]
    assert s["images_per_minute"] > 5 * 60.0 * len(paper.poses()) / t_stop


@pytest.fixture(scope="module")
def small():
    """Checkerboard in front of cam0 at 0.9 m, one placement: seconds."""
    rig = load_rig(RIG)
    rig.best = dict(rig.best, distances_m=[0.9], facing=["cam0"], max_placements=1)
    return rig, [b for b in budget.boards_of(rig) if b.name == "checker_9x6"]


def test_minutes_considers_both_modes_and_takes_the_better(small):
    rig, boards = small
    auto = budget.plan_best(rig, 2.0, boards, mode="auto")
    assert auto.continuous is not None and auto.comparison
    cont_score, stop_score = auto.continuous.score, budget._score(auto.stop_prediction, rig.best)
    better = "continuous" if cont_score < stop_score else "stop-and-go"
    triggered = any(c.trigger or c.trigger_service or c.trigger_topic for c in rig.cameras.values())
    # triggered cameras cannot stream a sweep: auto names the better mode but keeps stop-and-go
    assert auto.mode == ("stop-and-go" if triggered else better)
    assert auto.plan.continuous == (auto.mode == "continuous")
    if triggered and better == "continuous":
        assert "needs free-running cameras" in budget.format_best(auto)
        import dataclasses
        free = copy.copy(rig)
        free.cameras = {n: dataclasses.replace(c, trigger=False) for n, c in rig.cameras.items()}
        streaming = budget.plan_best(free, 2.0, boards, mode="auto")
        assert streaming.mode == "continuous" and streaming.plan.continuous
    ct = auto.continuous
    assert ct.turntable_s + ct.operator_s <= 120.0
    text = budget.format_best(auto)
    assert "stop-and-go:" in text and "continuous:" in text and ("taken: %s" % auto.mode) in text
    stop = budget.plan_best(rig, 2.0, boards, mode="stop-and-go")
    assert stop.continuous is None and not stop.plan.continuous and stop.mode == "stop-and-go"
    assert [p.key for p in stop.plan.poses()] == [p.key for p in auto.trial.plan.poses()]  # unchanged
    forced = budget.plan_best(rig, 2.0, boards, mode="continuous")
    assert forced.plan.continuous and forced.mode == "continuous"
    with pytest.raises(PlanningError, match="mode"):
        budget.plan_best(rig, 2.0, boards, mode="sometimes")


def test_plan_sweep_minutes_prints_both_and_the_rows(small, capsys, tmp_path):
    import yaml
    rig, _ = small
    path = str(tmp_path / "rig.yaml")
    with open(RIG) as f:
        doc = yaml.safe_load(f)
    doc["planning"]["best"].update(distances_m=[0.9], facing=["cam0"], max_placements=1)
    with open(path, "w") as f:
        yaml.safe_dump(doc, f)
    out_plan = str(tmp_path / "plan.yaml")
    code = plan_sweep.main(["--rig", path, "--minutes", "2", "--boards", "checker_9x6", "--mode", "continuous",
                            "--output", out_plan])
    out = capsys.readouterr().out
    assert code == 0
    assert "row   1" in out and "°/s" in out and "frames" in out and "images per minute" in out
    assert "limited by max velocity" in out or "limited by blur" in out
    assert "stop-and-go:" in out and "continuous:" in out and "taken: continuous" in out
    back = accuracy.load_plan_file(out_plan, copy.copy(rig))
    assert back.continuous
