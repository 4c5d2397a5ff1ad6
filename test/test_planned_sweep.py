"""Planning the sweep for accuracy (issue 9) through the installed tools: the sequencer's dry run
prints the predicted sigmas, and plan_sweep's plan file drives the sequencer.
No roscore; the workspace built and sourced. The planner's own tests: src/sweep_planner/test."""
import os
import re
import subprocess

import yaml

import harness

RIG = os.path.join(harness.ROOT, "config", "rig_nominal.yaml")


def rosrun(package, executable, *args, timeout=100):
    return subprocess.run(["rosrun", package, executable] + list(args), env=harness.ros_env("http://127.0.0.1:1"),
                          capture_output=True, text=True, timeout=timeout, cwd="/")


def sequencer(*args):
    return rosrun("capture_sequencer", "sequencer", *args)


def plan_sweep(*args):
    return rosrun("sweep_planner", "plan_sweep", *args)


def test_bad_planner_input_exits_2():
    out = plan_sweep("--rig", RIG)
    assert out.returncode == 2 and "give --target" in out.stderr, out.stdout + out.stderr


def test_dry_run_prints_predicted_sigmas_beside_the_plan(tmp_path):
    out = sequencer("--plan", "planned", "--rig", RIG, "--max-poses", "24", "--dry-run")
    assert out.returncode == 0, out.stderr
    assert "plan planned: 24 poses" in out.stdout
    assert re.search(r"cam0 -> cam1: rotation \([\d., ]+\) arcsec, translation \([\d., ]+\) mm", out.stdout), out.stdout
    assert "cam0 intrinsics: fx" in out.stdout
    paper = sequencer("--plan", "paper", "--rig", RIG, "--dry-run", "--predict")
    assert paper.returncode == 0 and "predicted 1-sigma" in paper.stdout, paper.stderr
    plain = sequencer("--plan", "paper", "--rig", RIG, "--dry-run")
    assert "predicted 1-sigma" not in plain.stdout


def test_plan_file_round_trip_through_the_sequencer(tmp_path):
    plan_file = str(tmp_path / "plan.yaml")
    predicted = str(tmp_path / "predicted.yaml")
    out = plan_sweep("--rig", RIG, "--max-poses", "20", "--output", plan_file,
                     "--predicted", predicted, "--quiet")
    assert out.returncode == 0, out.stderr
    doc = yaml.safe_load(open(plan_file))
    assert len(doc["poses"]) == 20
    pred = yaml.safe_load(open(predicted))
    assert pred["plan"]["num_poses"] == 20 and len(pred["camera_to_camera"]) == 1
    dry = sequencer("--plan-file", plan_file, "--rig", RIG, "--dry-run")
    assert dry.returncode == 0, dry.stderr
    assert "plan file: 20 poses" in dry.stdout
    lines = [l for l in dry.stdout.splitlines() if l.startswith("  ") and "outer" in l]
    assert len(lines) == 20
    first = doc["poses"][0]
    assert ("%+9.3f°" % first["outer_deg"]) in lines[0]
    assert "cam0 -> cam1: rotation" in dry.stdout
    bad = dict(doc)
    bad["poses"] = [dict(doc["poses"][0], camera="cam9")]
    bad_file = str(tmp_path / "bad.yaml")
    yaml.safe_dump(bad, open(bad_file, "w"))
    dry = sequencer("--plan-file", bad_file, "--rig", RIG, "--dry-run")
    assert dry.returncode == 2 and "cam9" in dry.stderr
    # a plan the core cannot predict (two images of one camera) is said so, and the dry run fails
    few = dict(doc)
    few["poses"] = [p for p in doc["poses"] if p["camera"] == "cam0"][:2]
    few_file = str(tmp_path / "few.yaml")
    yaml.safe_dump(few, open(few_file, "w"))
    dry = sequencer("--plan-file", few_file, "--rig", RIG, "--dry-run")
    assert dry.returncode == 4 and "the plan cannot be predicted" in dry.stderr, dry.stdout + dry.stderr
    assert "NOT USABLE" in dry.stdout
