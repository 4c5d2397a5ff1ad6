"""The sequencer's --plan best (issue 19): the best plan within a time budget, through the sequencer
(dry run, a recorded run against the fake turntable and cameras, killed mid-plan and resumed like
any other plan). Needs the workspace built and sourced. The planner itself (budget, soft limits,
visibility, plan file): src/sweep_planner/test/test_budget.py."""
import os

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
import harness  # noqa: E402
from test_sequencer import kill_sequencer_after, read_bag, run_sequencer, start_fakes  # noqa: E402

RIG = os.path.join(ROOT, "config", "rig_nominal.yaml")


def small_rig(tmp_path, distances=(0.6, 0.9)):
    """The nominal rig with the checkerboard only, in front of cam0, at two distances: a search of seconds."""
    doc = yaml.safe_load(open(RIG))
    doc["boards"] = [b for b in doc["boards"] if b["name"] == "checker_9x6"]
    doc["planning"]["best"].update(distances_m=list(distances), facing=["cam0"], max_placements=2)
    path = tmp_path / "rig_small.yaml"
    path.write_text(yaml.safe_dump(doc))
    return str(path)


def test_dry_run_prints_the_best_plan_and_refuses_no_budget(ros_master, tmp_path):
    import subprocess
    rig = small_rig(tmp_path)
    env = dict(ros_master.env)
    out = subprocess.run(["rosrun", "capture_sequencer", "sequencer", "--plan", "best", "--minutes", "2",
                          "--mode", "stop-and-go", "--operator-seconds", "30", "--rig", rig, "--dry-run"],
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "plan best:" in out.stdout and "best plan for 2.0 minutes" in out.stdout
    assert "cam0 -> cam1: rotation (" in out.stdout and "time: turntable" in out.stdout
    assert "limited by" in out.stdout
    bad = subprocess.run(["rosrun", "capture_sequencer", "sequencer", "--plan", "best", "--rig", rig, "--dry-run"],
                         env=env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--plan best needs --minutes" in bad.stderr


def test_best_plan_killed_mid_run_resumes_without_recapturing(nodes, rospy_client, tmp_path):
    rig = small_rig(tmp_path, distances=(0.9,))
    start_fakes(nodes, rospy_client, "--move-time", "0.3")
    bag = str(tmp_path / "run.bag")
    args = ["--plan", "best", "--minutes", "1", "--mode", "stop-and-go", "--rig", rig, "--limit", "10", "--no-pause"]
    kill_sequencer_after(nodes, rospy_client, args + ["--bag", bag], 3, 240.0)
    code, out = run_sequencer(nodes, *(args + ["--resume", bag]), timeout=240, name="sequencer_resumed")
    assert code == 0, out
    resumed = os.path.join(str(tmp_path), "run.resume1.bag")
    _, first, plan1, _ = read_bag(bag)
    _, second, plan2, progress2 = read_bag(resumed)
    assert plan1["plan"]["kind"] == "best" and plan1["plan"]["digest"] == plan2["plan"]["digest"]
    k1, k2 = [l["key"] for l in first], [l["key"] for l in second]
    assert first and not set(k1) & set(k2), "a pose was captured twice"
    assert len(set(k1) | set(k2)) == 10 and progress2[-1] == "done"
    assert all(l["segment"] == "checker_9x6_cam0_90cm" for l in first + second)
    # the prediction travels with the run, with the best plan's budget and times (here of the first
    # 10 poses, --limit: cam0 only, so no camera pair)
    pred = yaml.safe_load(open(str(tmp_path / "run.predicted.yaml")))
    assert pred["plan"]["kind"] == "best" and pred["plan"]["num_poses"] == 10
    assert pred["budget"]["minutes"] == 1.0 and pred["budget"]["placements"] == ["checker_9x6_cam0_90cm"]
