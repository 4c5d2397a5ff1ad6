"""The end of an entry point's run (scripts/sim_rig.py, scripts/real_rig.py): the report of the
result folder, then the one-sentence verdict as the last line.

    write_report(results_dir, env=None)   `calibration_report DIR` as a process; its index.html, or None
    print_verdict(results_dir, report)    the verdict line (calibration_report.verdict, its one home)
"""
import os
import subprocess
import sys


def write_report(results_dir, env=None, log=print):
    """The report (HTML + PNG) of the result folder, written by `rosrun calibration_report
    calibration_report DIR`; returns its index.html, or None (the reason printed)."""
    r = subprocess.run(["rosrun", "calibration_report", "calibration_report", results_dir], env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    if r.returncode == 0:
        path = os.path.join(results_dir, "report", "index.html")
        log("report: %s" % path)
        return path
    log("the report could not be written:\n%s" % r.stdout.decode("utf-8", "replace")[-2000:])
    return None


def print_verdict(results_dir, report=None):
    """The last line: the one-sentence verdict of the result folder, with the report's path."""
    from calibration_report import verdict
    sys.stderr.flush()
    print(verdict.verdict(results_dir).line(report), flush=True)
