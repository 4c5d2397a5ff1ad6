"""Issue 31: the preflight against the sim, with the sim's encoder noise, ringing and a camera's clock
set to known values: each measured within 20 % (noise, ringing) or 2 ms (the clock) of the truth, the
findings and proposals that follow, and a sweep refused while the clock is left to fix.

    source scripts/env.sh
    /usr/bin/python3 -m pytest -p no:cacheprovider -v test/test_preflight.py
"""
import math
import os

import yaml

import harness

ROOT = harness.ROOT
PY = "/usr/bin/python3"


def sim_rig(args, timeout=400):
    return harness.run_offline([PY, os.path.join(ROOT, "scripts", "sim_rig.py")] + args, timeout, merge=True)


def test_preflight_measures_the_sims_noise_ringing_and_clock(tmp_path):
    harness.require_built("rig_preflight", "rig_camera", "turntable_driver", "turntable_calibration", "capture_sequencer")
    noise, (amp, freq, tau), offset, dwell = 1.5, (30.0, 6.0, 0.2), 0.030, 0.2
    out = tmp_path / "pf"
    rc, log = sim_rig(["--preflight", "--output", str(out), "--settle-dwell-s", str(dwell),
                       "--encoder-noise-arcsec", str(noise), "--ringing", "%g,%g,%g" % (amp, freq, tau),
                       "--camera-clock-offset", "cam1:%g" % offset, "--seed", "4"])
    print(log[log.find("=== Preflight"):])
    assert rc == 5, log[-4000:]          # the ringing and the clock are to fix
    assert "PREFLIGHT: FIX THIS FIRST" in log
    pre = yaml.safe_load(open(out / "preflight" / "preflight.yaml"))["preflight"]
    m = pre["measured"]
    for ax in m["axes"]:
        n = ax["noise"]
        assert abs(n["sample_sigma_arcsec"] / noise - 1) < 0.2, n
        assert abs(n["window_mean_sigma_arcsec"] / (noise / math.sqrt(10)) - 1) < 0.2, n  # white: sigma / sqrt(10 samples)
        for mv in ax["moves"]:
            r = mv["ringing"]
            assert mv["success"] and r["resolved"], mv
            assert abs(r["amplitude_arcsec"] / amp - 1) < 0.2, r
            assert abs(r["time_constant_s"] / tau - 1) < 0.2, r
            assert abs(r["frequency_hz"] / freq - 1) < 0.05, r
            truth_left = amp * math.exp(-mv["settle_time_s"] / tau)  # the model's envelope at the settle
            assert abs(mv["left_at_settle_arcsec"] / truth_left - 1) < 0.2, (mv, truth_left)
    clocks = {c["name"]: c["clock"] for c in m["cameras"]}
    assert abs(clocks["cam1"]["upper_ms"] - offset * 1e3) < 2.0, clocks
    assert abs(clocks["cam0"]["upper_ms"]) < 2.0, clocks
    for c in m["cameras"]:
        assert c["board"]["seen"] and c["corner_noise"]["measured"], c
        assert 0.001 < c["corner_noise"]["sigma_px"] < 0.02, c["corner_noise"]
    found = {(f["subject"], f["item"]): f for f in pre["findings"]}
    assert found[("cam1", "clock")]["verdict"] == "fix this first" and "chrony" in found[("cam1", "clock")]["todo"]
    assert found[("cam0", "clock")]["verdict"] == "go"
    assert found[("turntable", "ringing")]["verdict"] == "fix this first"
    assert found[("outer", "encoder noise")]["verdict"] == "fix this first"   # 1.5" measured, 1" assumed
    p = pre["proposed"]
    assert p["solver"]["pairing"]["encoder_noise_arcsec"] == p["turntable"]["settle"]["encoder_noise_arcsec"]
    assert abs(p["solver"]["pairing"]["encoder_noise_arcsec"] / noise - 1) < 0.2
    assert p["turntable"]["settle"]["dwell_s"] > dwell
    # the sweep is refused while the clock is left to fix, naming it
    rc, log = sim_rig(["--use-preflight", str(out / "preflight" / "preflight.yaml"), "--output", str(tmp_path / "run"),
                       "--limit", "2"], 60)
    assert rc == 5, log[-3000:]
    assert "cam1 clock" in log and "chrony" in log, log[-3000:]
