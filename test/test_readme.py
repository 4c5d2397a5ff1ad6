"""Every command of README.md runs as written (issue 30): each command of its shell code blocks and
of its inline code that is a script or `rosrun PKG TOOL` is run with `--help` and must exit 0. No
master: the tools get a master URI nobody listens at (they must answer --help without one).

What counts as a command, and the rule for the rest (written once, here):
- fenced code blocks tagged bash or sh, one command per line (a trailing `\\` joins lines; `#` starts
  a comment; `&&`, `||`, `;`, `|` and `&` separate commands; leading `VAR=value` assignments are
  dropped), and inline code spans (`...`) anywhere that start with `rosrun ` or `bash `, or with a
  script of scripts/ or bench/ (a name ending in .sh or .py; `scripts/debian-packages.txt` or `bench/`
  name a file or a folder). Blocks tagged otherwise (yaml) are configuration, not commands.
- `bash scripts/X`, `scripts/X`, `bench/X`: the script must exist (and be executable when called
  without `bash`); it is run with --help.
- `rosrun PKG TOOL ...`: run as `rosrun PKG TOOL --help`.
- `source FILE` / `. FILE`: the file must exist (a shell can only source it, --help means nothing).
- any other first word (roscore, rosservice, rostopic, Xvfb, /usr/bin/python3, ...): a program of
  the Debian package list that talks to a running graph or display; it must be installed (on PATH).
"""
import os
import re
import shlex
import shutil
import subprocess
import time

import pytest

import harness

ROOT = harness.ROOT
README = os.path.join(ROOT, "README.md")
SHELL_BLOCK_TAGS = ("bash", "sh")
INLINE_PREFIXES = ("rosrun ", "bash ", "scripts/", "bench/")
SCRIPT_SUFFIXES = (".sh", ".py")
HELP_TIMEOUT_S = 30


def readme_commands(text):
    """[(line number, command words)] of README text, by the rules of this module's docstring."""
    commands = []
    in_block, tag, pending, pending_line = False, "", "", 0
    for n, line in enumerate(text.splitlines(), 1):
        fence = re.match(r"^\s*```(\w*)", line)
        if fence:
            in_block, tag = (not in_block), fence.group(1).lower()
            continue
        if in_block:
            if tag not in SHELL_BLOCK_TAGS:
                continue
            if not pending:
                pending_line = n
            stripped = line.rstrip()
            if stripped.endswith("\\"):
                pending += stripped[:-1] + " "
                continue
            commands += [(pending_line, c) for c in _split(pending + stripped)]
            pending = ""
            continue
        for span in re.findall(r"`([^`]+)`", line):
            if span.startswith(("scripts/", "bench/")) and not span.split()[0].endswith(SCRIPT_SUFFIXES):
                continue  # a file or folder named in the text (scripts/debian-packages.txt, bench/)
            if span.startswith(INLINE_PREFIXES):
                commands += [(n, c) for c in _split(span)]
    return commands


def _split(line):
    """The commands of one shell line: comments dropped, split at the shell's separators, leading
    variable assignments dropped; each as a list of words."""
    out, cur = [], []
    for w in shlex.split(line, comments=True) + [";"]:
        if w in ("&&", "||", ";", "|", "&"):
            while cur and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", cur[0]):
                cur.pop(0)
            if cur:
                out.append(cur)
            cur = []
        else:
            cur.append(w)
    return out


def help_command(words):
    """The --help command for README words, or (None, reason to check instead)."""
    first = words[0]
    if first == "bash" and len(words) > 1:
        return ["bash", os.path.join(ROOT, words[1]), "--help"], None
    if first.startswith(("scripts/", "bench/")):
        return [os.path.join(ROOT, first), "--help"], None
    if first == "rosrun":
        assert len(words) >= 3, "rosrun needs PKG TOOL: %s" % " ".join(words)
        return ["rosrun", words[1], words[2], "--help"], None
    if first in ("source", "."):
        return None, "source"
    return None, "program"


def test_readme_is_short_and_for_users():
    text = open(README).read()
    assert len(text.splitlines()) <= 300, "README.md has %d lines (at most 300)" % len(text.splitlines())
    # a lab notebook's marks: commit hashes, the machine it was measured on, before/previous columns
    for pattern in (r"\bcommit [0-9a-f]{7,40}\b", r"\b[0-9a-f]{7}\)", r"this loaded", r"2-core machine",
                    r"\| *(before|previous)\b", r"\((before|previous)[;)]", r"[Mm]easured before"):
        m = re.search(pattern, text)
        assert m is None, "README.md holds %r: measured history belongs in docs/results.md" % m.group(0)


def test_the_rules_find_the_commands():
    """The parser itself, on a README of known commands (an oracle written by hand)."""
    text = "\n".join([
        "```bash", "bash scripts/run_sim.sh      # the main job", "roscore &",
        "DISPLAY=:1 scripts/open_rviz.sh DIR --offline", "rosrun a b --x 1 \\", "    --y 2 && rosrun c d", "```",
        "```yaml", "board: {type: charuco}", "```",
        "| task | `rosrun turntable_calibration calibrate_bag --bag F` |", "text `--plan paper` and `source scripts/env.sh`"])
    got = [c for _, c in readme_commands(text)]
    assert got == [["bash", "scripts/run_sim.sh"], ["roscore"], ["scripts/open_rviz.sh", "DIR", "--offline"],
                   ["rosrun", "a", "b", "--x", "1", "--y", "2"], ["rosrun", "c", "d"],
                   ["rosrun", "turntable_calibration", "calibrate_bag", "--bag", "F"]], got


def test_every_readme_command_answers_help():
    harness.require_built("turntable_calibration", "capture_sequencer", "sweep_planner", "calibration_report",
                          "calibration_validation", "rig_sim")
    commands = readme_commands(open(README).read())
    assert len(commands) >= 20, commands  # the README's commands were found at all
    env = harness.ros_env("http://127.0.0.1:1")  # nobody listens there: --help needs no master
    seen, failures = set(), []
    t0 = time.time()
    for line, words in commands:
        cmd, check = help_command(words)
        if cmd is None:
            if check == "source":
                if not os.path.isfile(os.path.join(ROOT, words[1])):
                    failures.append("README.md:%d: `%s`: no such file" % (line, " ".join(words)))
            elif shutil.which(words[0], path=env["PATH"]) is None:
                failures.append("README.md:%d: `%s`: %s is not installed" % (line, " ".join(words), words[0]))
            continue
        key = tuple(cmd)
        if key in seen:
            continue
        seen.add(key)
        if cmd[0] != "rosrun":
            script = cmd[1] if cmd[0] == "bash" else cmd[0]
            if not os.path.isfile(script):
                failures.append("README.md:%d: `%s`: no such script" % (line, " ".join(words)))
                continue
            if cmd[0] != "bash" and not os.access(script, os.X_OK):
                failures.append("README.md:%d: `%s`: not executable" % (line, " ".join(words)))
                continue
        try:
            p = subprocess.run(cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               timeout=HELP_TIMEOUT_S, stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            failures.append("README.md:%d: `%s`: no answer within %d s" % (line, " ".join(cmd), HELP_TIMEOUT_S))
            continue
        out = p.stdout.decode("utf-8", "replace")
        if p.returncode != 0:
            failures.append("README.md:%d: `%s` exited %d:\n%s" % (line, " ".join(cmd), p.returncode, out[-1500:]))
        elif not out.strip():
            failures.append("README.md:%d: `%s` printed no help" % (line, " ".join(cmd)))
    print("%d commands, %d distinct --help runs in %.1f s" % (len(commands), len(seen), time.time() - t0))
    assert not failures, "\n".join(failures)


# scripts/ and bench/ hold programs, but for the package list and the file a shell sources.
NOT_PROGRAMS = ("scripts/debian-packages.txt", "scripts/env.sh")


def test_every_program_of_scripts_and_bench_is_executable_and_answers_help():
    """What a user (scripts/) or a developer (bench/) runs is executable in git's checkout and answers
    --help without a master, also when the README does not name it."""
    harness.require_built("calibration_validation", "sweep_planner")
    env = harness.ros_env("http://127.0.0.1:1")
    failures = []
    for folder in ("scripts", "bench"):
        for name in sorted(os.listdir(os.path.join(ROOT, folder))):
            rel = "%s/%s" % (folder, name)
            path = os.path.join(ROOT, rel)
            if rel in NOT_PROGRAMS or not os.path.isfile(path):
                continue
            if not os.access(path, os.X_OK):
                failures.append("%s: not executable" % rel)
                continue
            p = subprocess.run([path, "--help"], env=env, cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, timeout=HELP_TIMEOUT_S, stdin=subprocess.DEVNULL)
            if p.returncode != 0 or not p.stdout.strip():
                failures.append("%s --help exited %d:\n%s" % (rel, p.returncode, p.stdout.decode()[-800:]))
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("words, expect", [
    (["rosrun", "turntable_calibration", "no_such_tool"], "rosrun"),
    (["scripts/no_such_script.sh"], "script"),
])
def test_a_command_that_does_not_exist_fails(words, expect):
    """The check must fail on a README command that does not exist (a test of the test)."""
    cmd, _ = help_command(words)
    if expect == "script":
        assert not os.path.isfile(cmd[0])
        return
    p = subprocess.run(cmd, env=harness.ros_env("http://127.0.0.1:1"), stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT, timeout=HELP_TIMEOUT_S)
    assert p.returncode != 0, p.stdout
