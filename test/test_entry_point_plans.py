"""Every plan the sequencer takes reaches it from the two entry points (issue 22): scripts/sim_rig.py
(the main job) runs a small --plan-file end to end against the sim truth, and scripts/real_rig.py takes
config/real_rig.yaml's `plan:` key and its own plan options (dry run: no rig, no master).
The options themselves: src/capture_sequencer/test/test_plan_options.py."""
import json
import os
import subprocess
import sys

import yaml

import harness

RIG = os.path.join(harness.ROOT, "config", "rig_nominal.yaml")
SIM_RIG = os.path.join(harness.ROOT, "scripts", "sim_rig.py")
REAL_RIG = os.path.join(harness.ROOT, "scripts", "real_rig.py")


def run(cmd, timeout):
    return subprocess.run([sys.executable] + cmd, env=harness.ros_env("http://127.0.0.1:1"), cwd="/",
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout)


def test_main_job_runs_a_plan_file_end_to_end(small_plan_main_job):
    job = small_plan_main_job  # conftest: sim_rig.py --plan-file (18 poses), run once per session
    plan_file, poses, out = job["plan_file"], job["poses"], job["out"]
    assert len(poses) == 18
    assert job["returncode"] == 0, job["stdout"][-4000:]
    printout = job["stdout"]
    # the sequencer drove exactly the file's poses
    from capture_sequencer import bagio
    rec, captures, _ = bagio.read_capture_log(os.path.join(out, "sweep.bag"))
    assert rec["plan"]["kind"] == "file" and "--plan-file" in rec["arguments"], rec["arguments"]
    driven = [(q["camera"], round(q["outer"], 6), round(q["inner"], 6)) for s in rec["plan"]["segments"]
              for q in s["poses"]]
    import math
    assert sorted(driven) == sorted((p["camera"], round(math.radians(p["outer_deg"]), 6),
                                     round(math.radians(p["inner_deg"]), 6)) for p in poses)
    assert len(captures) == 18
    # printed against the truth, with the plan and its predicted 1-sigma beside the reported one
    assert "=== Camera-to-camera extrinsics (T_cam0_camN): estimate vs sim truth ===" in printout
    assert "=== The plan ===" in printout and "file plan: 18 poses (cam0 9, cam1 9), 18 captured" in printout
    assert "cam0 -> cam1" in printout.split("=== The plan ===")[1]
    s = json.load(open(os.path.join(out, "summary.json")))
    assert s["plan"] == "plan file " + plan_file and s["plan_arguments"][:2] == ["--plan-file", plan_file]
    rel = s["camera_to_camera"][0]
    for i in range(3):  # a solve that means something, not just an exit code
        assert abs(rel["rotation_error_rad"][i]) < 4 * rel["rotation_sigma_rad"][i], (i, rel)
        assert abs(rel["translation_error_m"][i]) < 4 * rel["translation_sigma_m"][i], (i, rel)
    assert os.path.exists(os.path.join(out, "results", "predicted.yaml"))


def test_main_job_refuses_a_missing_plan_file_before_starting_anything(tmp_path):
    out = str(tmp_path / "run")
    r = run([SIM_RIG, "--plan-file", str(tmp_path / "nope.yaml"), "--output", out], timeout=60)
    assert r.returncode == 2 and "--plan-file %s: no such file" % (tmp_path / "nope.yaml") in r.stdout, r.stdout
    assert not os.path.exists(out)


def test_main_job_takes_the_sequencers_plan_names():
    r = run([SIM_RIG, "--help"], timeout=60)
    assert r.returncode == 0
    for opt in ("--plan {paper,coverage,planned", "--plan-file", "--max-poses", "--target-rotation-arcsec",
                "--target-translation-mm", "--corner-sigma-px"):
        assert opt in r.stdout, opt


def real_rig_config(tmp_path, plan):
    cfg = yaml.safe_load(open(os.path.join(harness.ROOT, "config", "real_rig.yaml")))
    for k in ("calibration", "rig"):
        cfg[k] = os.path.join(harness.ROOT, "config", cfg[k])
    cfg["turntable"]["config"] = os.path.join(harness.ROOT, "config", cfg["turntable"]["config"])
    cfg["plan"] = plan
    path = tmp_path / "real_rig.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return str(path)


def test_real_rig_takes_the_planned_plan_from_its_config(tmp_path):
    harness.require_built("capture_sequencer", "sweep_planner")
    cfg = real_rig_config(tmp_path, "planned --max-poses 24")
    r = run([REAL_RIG, "--config", cfg, "--output", str(tmp_path / "out"), "--dry-run"], timeout=200)
    assert r.returncode == 0, r.stdout
    assert "plan planned: 24 poses" in r.stdout, r.stdout
    assert "predicted 1-sigma" in r.stdout


def test_real_rig_plan_file_relative_to_its_config_and_command_line_override(tmp_path):
    harness.small_plan_file(str(tmp_path / "small_plan.yaml"))
    cfg = real_rig_config(tmp_path, "--plan-file small_plan.yaml")  # beside the config, run from /
    r = run([REAL_RIG, "--config", cfg, "--output", str(tmp_path / "out"), "--dry-run"], timeout=200)
    assert r.returncode == 0 and "plan file: 18 poses" in r.stdout, r.stdout
    # the command line's plan options replace the config's plan
    r = run([REAL_RIG, "--config", cfg, "--output", str(tmp_path / "out"), "--dry-run", "--plan", "paper"],
            timeout=200)
    assert r.returncode == 0 and "plan paper: 32 poses" in r.stdout, r.stdout


def test_real_rig_bad_plan_key_names_the_file_and_key(tmp_path):
    cfg = real_rig_config(tmp_path, "planned --max-pose 24")
    r = run([REAL_RIG, "--config", cfg, "--output", str(tmp_path / "out"), "--dry-run"], timeout=60)
    assert r.returncode == 2 and "real_rig: %s: plan: unrecognized arguments: --max-pose" % cfg in r.stdout, r.stdout
    cfg = real_rig_config(tmp_path, "--plan-file missing.yaml")
    r = run([REAL_RIG, "--config", cfg, "--output", str(tmp_path / "out"), "--dry-run"], timeout=60)
    assert r.returncode == 2 and "missing.yaml: no such file" in r.stdout, r.stdout
    assert not os.path.exists(str(tmp_path / "out"))
