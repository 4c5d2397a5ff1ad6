"""Tools that moved keep their old rosrun names (issue 13, "names that say what they hold"): the old
name forwards every argument and the exit status to the new home, with a deprecation note. No master.

    rosrun rig_camera make_sim_bag                -> rosrun rig_sim make_sim_bag
    rosrun multicam_positioning paper_validation  -> rosrun calibration_validation paper_validation
"""
import subprocess

import pytest

import harness


def run(*cmd):
    p = subprocess.run(list(cmd), env=harness.ros_env("http://127.0.0.1:1"), capture_output=True, text=True,
                       timeout=60)
    return p.returncode, p.stdout, p.stderr


@pytest.mark.parametrize("old, new, tool", [
    ("rig_camera", "rig_sim", "make_sim_bag"),
    ("multicam_positioning", "calibration_validation", "paper_validation"),
])
def test_old_name_forwards_arguments_and_exit_status(old, new, tool):
    harness.require_built(old, new)
    rc_new, out_new, _ = run("rosrun", new, tool, "--help")
    assert rc_new == 0 and "usage: %s" % tool in out_new, out_new
    rc, out, err = run("rosrun", old, tool, "--help")
    assert rc == 0, err
    assert out == out_new                       # the same program answered
    assert "'rosrun %s %s' is now 'rosrun %s %s'; the old name is deprecated" % (old, tool, new, tool) in err, err
    rc_bad_new, _, err_new = run("rosrun", new, tool, "--no-such-option")
    rc_bad, _, err_bad = run("rosrun", old, tool, "--no-such-option")
    assert rc_bad == rc_bad_new != 0, (err_bad, err_new)
    assert err_new.strip() in err_bad
