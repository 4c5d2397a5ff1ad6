"""The preflight's judgement (rig_preflight.judge) and its file (rig_preflight.files), no ROS: each
rule on measurements made here, with the verdict and the proposal worked out by hand."""
import math
import os

import pytest
import yaml

from rig_preflight import files, judge

SETTLE = {"tolerance_arcsec": 5.0, "dwell_s": 0.2, "standstill_window_s": 0.1}
F_PX = {"cam0": 1255.0, "cam1": 1256.0}


def axis(name, sigma, window_mean=None, moves=()):
    wm = window_mean if window_mean is not None else sigma / math.sqrt(10)
    return {"name": name, "noise": {"measured": True, "sample_sigma_arcsec": sigma, "window_mean_sigma_arcsec": wm,
                                    "white_window_mean_sigma_arcsec": sigma / math.sqrt(10), "windows": 59},
            "moves": list(moves)}


def ring_move(amp=30.0, tau=0.15, settle_time=0.47, reached=0.1, resolved=True):
    return {"target_deg": 1.0, "step_deg": 3.0, "success": True, "settle_time_s": settle_time,
            "ringing": {"resolved": resolved, "amplitude_arcsec": amp, "frequency_hz": 5.0, "time_constant_s": tau},
            "left_at_settle_arcsec": amp * math.exp(-settle_time / tau) if resolved else 0.0,
            "reached_error_arcsec": reached}


def camera(name, sigma_px=0.004, corners=54, seen=True, upper_ms=0.1, lower_ms=-90.0, captures=8, failed=0,
           shift=0.001):
    return {"name": name, "first_pose_deg": [-4.5, -4.5], "captures": captures, "failed": failed,
            "failures": ["/%s/capture: timeout" % name] if failed else [], "trigger_round_trip_ms": 100.0,
            "delivery_ms": 95.0, "clock": {"measured": True, "one_way_offset_ms": -95.0, "bracketed": True,
                                           "lower_ms": lower_ms, "upper_ms": upper_ms, "triggers": 8},
            "board": {"seen": seen, "corners": corners if seen else 0, "corners_total": 54, "coverage": 0.1,
                      "sharpness": 88.0, "reason": "" if seen else "no checkerboard pattern found"},
            "corner_noise": {"measured": seen, "sigma_px": sigma_px, "images": 8, "corners": corners,
                             "max_shift_px": shift, "detector_sigma_px": sigma_px}}


def measured(axes, cams, noise=1.0, accuracy=0.0):
    return {"window_s": 0.1, "axes": axes, "cameras": cams, "problems": [], "failed_moves": [],
            "assumed": {"encoder_noise_arcsec": noise, "angle_accuracy_arcsec": accuracy, "clock_warn_offset_s": 0.01,
                        "clock_max_offset_s": 0.1, "clock_max_latency_s": 0.5, "min_sharpness": 4.0}}


def by(findings, item, subject=None):
    return [f for f in findings if f.item == item and (subject is None or f.subject == subject)]


def test_the_sims_ringing_at_a_short_dwell_asks_for_the_dwell_that_the_corners_need():
    m = measured([axis("outer", 1.0, moves=[ring_move()]), axis("inner", 1.0, moves=[ring_move()])],
                 [camera("cam0"), camera("cam1")])
    findings, proposed = judge.judge(m, SETTLE, F_PX, 0.02)
    r = by(findings, "ringing")[0]
    assert r.verdict == judge.FIX and r.fixed_by_proposal
    # corners resolve 0.004 / 1256 / sqrt(54) rad = 0.089", half the window mean's noise 0.5 / sqrt(10) = 0.158":
    # the larger; 30" decays to it 0.15 ln(30/0.158) = 0.787 s after the motion; the band was entered at
    # 0.47 - 0.2 = 0.27 s: the dwell 0.517 s, rounded up to 0.55 s
    target = max(0.004 / 1256.0 / math.sqrt(54) / judge.ARCSEC, 0.5 / math.sqrt(10))
    need = 0.15 * math.log(30.0 / target) - 0.27
    assert proposed["turntable"]["settle"]["dwell_s"] == pytest.approx(math.ceil(need / 0.05) * 0.05)
    assert "settle.dwell_s 0.55" in r.todo
    assert judge.verdict(findings) == judge.FIX
    assert judge.verdict(findings, proposals_taken=True) == judge.GO
    assert by(findings, "encoder noise", "outer")[0].verdict == judge.GO


def test_the_main_jobs_dwell_leaves_nothing_to_fix():
    # 0.6 s dwell: 30" exp(-0.87/0.15) = 0.09" left, below half the window noise (0.16"): go
    m = measured([axis("outer", 1.0, moves=[ring_move(settle_time=0.87)]), axis("inner", 1.0)],
                 [camera("cam0"), camera("cam1")])
    findings, proposed = judge.judge(m, dict(SETTLE, dwell_s=0.6), F_PX, 0.02)
    assert by(findings, "ringing")[0].verdict == judge.GO
    assert "dwell_s" not in (proposed.get("turntable") or {}).get("settle", {})


def test_noise_three_times_the_assumed_is_a_fix_and_a_tight_tolerance_too():
    m = measured([axis("outer", 3.0), axis("inner", 2.9)], [camera("cam0")])
    findings, proposed = judge.judge(m, SETTLE, F_PX, 0.02)
    assert by(findings, "encoder noise", "outer")[0].verdict == judge.FIX
    assert proposed["solver"]["pairing"]["encoder_noise_arcsec"] == 3.0   # the larger axis
    assert proposed["turntable"]["settle"]["encoder_noise_arcsec"] == 3.0
    # the planner's: an image's angles, the window mean's noise (3" / sqrt(10) here)
    assert proposed["rig"]["turntable"]["encoder_sigma_arcsec"] == 0.95
    tol = by(findings, "settle tolerance")[0]
    assert tol.verdict == judge.FIX and proposed["turntable"]["settle"]["tolerance_arcsec"] == 12.0  # 4 x 3"
    # no short move settled: the ringing is not measured, and that is not fixed by a proposal
    assert by(findings, "ringing")[0].verdict == judge.FIX and not by(findings, "ringing")[0].fixed_by_proposal


def test_pessimistic_noise_is_a_note_and_a_constant_reading_proposes_nothing():
    m = measured([axis("outer", 0.3), axis("inner", 0.0)], [camera("cam0")])
    findings, proposed = judge.judge(m, SETTLE, F_PX, 0.02)
    assert by(findings, "encoder noise", "outer")[0].verdict == judge.NOTE
    assert by(findings, "encoder noise", "inner")[0].verdict == judge.NOTE
    assert "does not vary at rest" in by(findings, "encoder noise", "inner")[0].todo
    assert proposed["solver"]["pairing"]["encoder_noise_arcsec"] == 0.3


def test_correlated_noise_becomes_the_angle_accuracy():
    # a 0.1 s mean keeps 1.0" where white noise would leave 0.32": sqrt(1 - 0.1) = 0.95" no averaging removes
    m = measured([axis("outer", 1.0, window_mean=1.0), axis("inner", 1.0)], [camera("cam0")])
    findings, proposed = judge.judge(m, SETTLE, F_PX, 0.02)
    c = by(findings, "correlated encoder noise")[0]
    assert c.verdict == judge.FIX and c.fixed_by_proposal
    assert proposed["solver"]["pairing"]["angle_accuracy_arcsec"] == pytest.approx(0.95)


def test_a_clock_fifty_ms_ahead_a_board_not_seen_and_a_silent_camera_block_the_sweep():
    cams = [camera("cam0", upper_ms=50.1, lower_ms=-30.0), camera("cam1", seen=False),
            camera("cam2", captures=8, failed=8)]
    m = measured([axis("outer", 1.0, moves=[ring_move(settle_time=1.0)]), axis("inner", 1.0)], cams)
    findings, _ = judge.judge(m, SETTLE, dict(F_PX, cam2=1200.0), 0.02)
    clock = by(findings, "clock", "cam0")[0]
    assert clock.verdict == judge.FIX and "chrony" in clock.todo and not clock.fixed_by_proposal
    board = by(findings, "board at the first pose", "cam1")[0]
    assert board.verdict == judge.FIX and "move the board or the plan" in board.todo
    assert by(findings, "exposures", "cam2")[0].verdict == judge.FIX
    assert judge.verdict(findings, proposals_taken=True) == judge.FIX
    # a clock behind by 30 ms: the upper bound says so
    m = measured([axis("outer", 1.0), axis("inner", 1.0)], [camera("cam0", upper_ms=-30.0, lower_ms=-130.0)])
    findings, _ = judge.judge(m, SETTLE, F_PX, 0.02)
    assert "BEHIND" in by(findings, "clock")[0].todo


def test_identical_frames_are_not_a_corner_noise_of_zero():
    m = measured([axis("outer", 1.0), axis("inner", 1.0)], [camera("cam0", sigma_px=0.0, shift=0.0)])
    findings, proposed = judge.judge(m, SETTLE, F_PX, 0.02)
    assert "one frame" in by(findings, "corner noise")[0].measured
    assert "corner_sigma_px" not in (proposed.get("rig") or {}).get("planning", {})


def test_a_scene_that_moves_between_exposures_is_named():
    m = measured([axis("outer", 1.0), axis("inner", 1.0)], [camera("cam0", shift=0.3)])
    findings, _ = judge.judge(m, SETTLE, F_PX, 0.02)
    f = by(findings, "corner noise")[0]
    assert f.verdict == judge.FIX and "vibration" in f.todo


def test_a_second_preflight_keeps_the_first_ones_proposals():
    first = {"turntable": {"settle": {"tolerance_arcsec": 12.5, "encoder_noise_arcsec": 3.0}},
             "solver": {"pairing": {"encoder_noise_arcsec": 3.0}}}
    second = {"turntable": {"settle": {"dwell_s": 0.55, "tolerance_arcsec": 13.0}}}
    m = judge.merge_proposals(first, second)
    assert m["turntable"]["settle"] == {"tolerance_arcsec": 13.0, "encoder_noise_arcsec": 3.0, "dwell_s": 0.55}
    assert m["solver"]["pairing"]["encoder_noise_arcsec"] == 3.0
    assert judge.round_up(0.7, 0.05) == 0.7 and repr(judge.round_up(0.81, 0.05)) == "0.85"


def test_a_camera_whose_first_pose_was_not_reached_says_so():
    m = measured([axis("outer", 1.0), axis("inner", 1.0)], [camera("cam1", captures=0)])
    m["failed_moves"] = ["the move to outer 10 deg inner 0 deg failed: did not settle"]
    findings, _ = judge.judge(m, SETTLE, F_PX, 0.02)
    f = by(findings, "exposures", "cam1")[0]
    assert f.verdict == judge.FIX and "first pose" in f.todo and "running" not in f.todo


def test_the_file_round_trip_and_its_use(tmp_path):
    m = measured([axis("outer", 3.0, moves=[ring_move()]), axis("inner", 3.0, moves=[ring_move()])],
                 [camera("cam0")])
    findings, proposed = judge.judge(m, SETTLE, F_PX, 0.02)
    path = str(tmp_path / "preflight.yaml")
    files.write(path, files.document(findings, judge.verdict(findings), proposed, {"poses": 32}, {}, m))
    pre = files.usable(path)   # everything it found, its proposals fix
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    tt = os.path.join(root, "config", "turntable.yaml")
    solver = os.path.join(root, "config", "solver.yaml")
    out_tt, out_solver, out_rig = files.apply_all(pre, path, str(tmp_path), tt, solver,
                                                  os.path.join(root, "config", "rig_nominal.yaml"))
    assert yaml.safe_load(open(out_tt))["settle"]["tolerance_arcsec"] == 12.5  # 4 x 3" + 0.1" reached, up to 0.5"
    assert yaml.safe_load(open(out_solver))["pairing"]["encoder_noise_arcsec"] == 3.0
    assert yaml.safe_load(open(out_rig))["planning"]["corner_sigma_px"] == 0.004
    assert open(out_tt).readline().startswith("# %s with the values the preflight" % tt)
    # a copy applied again (sim_rig plans a best plan on the preflight's rig, then applies all):
    # the same file, the same values, not a copy of the copy
    again = files.apply(pre, out_rig, "rig", str(tmp_path), path)
    assert again == out_rig and yaml.safe_load(open(again))["planning"]["corner_sigma_px"] == 0.004
    assert not any(n.endswith("_preflight_preflight.yaml") for n in os.listdir(str(tmp_path)))
    # a clock to fix: refused, naming it
    findings, proposed = judge.judge(measured([axis("outer", 1.0), axis("inner", 1.0)],
                                              [camera("cam0", upper_ms=50.0)]), SETTLE, F_PX, 0.02)
    files.write(path, files.document(findings, judge.verdict(findings), proposed, {}, {}, {}))
    with pytest.raises(files.PreflightRefused, match="cam0 clock"):
        files.usable(path)
    (tmp_path / "bad.yaml").write_text("preflight: {format: 7}\n")
    with pytest.raises(files.PreflightFileError, match="format 7"):
        files.read(str(tmp_path / "bad.yaml"))
    with pytest.raises(files.PreflightFileError, match="no such file|No such file"):
        files.read(str(tmp_path / "missing.yaml"))
