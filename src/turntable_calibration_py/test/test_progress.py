"""The Python tools' progress (turntable_calibration_py.progress) on the core's rule (progress.h):
in a log a line at the start, at most one per 5 s after 10 % more progress, the final line always;
on a terminal a line redrawn in place. ROS-free; the installed package (source install/setup.bash)."""
import io

from turntable_calibration_py.progress import ProgressLine, ProgressThrottle


def test_a_log_gets_the_start_one_line_per_ten_percent_and_the_end():
    out = io.StringIO()  # not a terminal
    line = ProgressLine(out)
    assert not line.terminal
    shown = [k for k in range(3301) if line.show(k, 3300, "pose %d of 3300" % k, seconds=0.6 * k)]
    assert shown == [0, 330, 660, 990, 1320, 1650, 1980, 2310, 2640, 2970, 3300]
    text = out.getvalue()
    assert "\r" not in text and text.splitlines()[-1] == "pose 3300 of 3300"
    line.say("DONE")
    assert out.getvalue().endswith("pose 3300 of 3300\nDONE\n")


def test_a_fast_stage_in_a_log_is_its_first_and_last_line_and_a_new_stage_starts_again():
    out = io.StringIO()
    line = ProgressLine(out)
    assert sum(line.show(k, 1000, "k %d" % k, seconds=k * 1e-3) for k in range(1001)) == 2
    line.stage()
    assert line.show(0, 5, "next stage", seconds=0.0)
    assert out.getvalue().splitlines() == ["k 0", "k 1000", "next stage"]


def test_a_terminal_line_is_redrawn_in_place_and_a_message_ends_it():
    out = io.StringIO()
    line = ProgressLine(out, terminal=True)
    assert line.show(0, 10, "one", seconds=0.0)
    assert not line.show(1, 10, "too soon", seconds=0.1)
    assert line.show(2, 10, "two", seconds=0.3)
    line.say("a message")
    assert line.show(10, 10, "end", seconds=0.35)
    assert out.getvalue() == "\r\033[Kone\r\033[Ktwo\na message\n\r\033[Kend\n"


def test_the_rule_is_the_cores():
    t = ProgressThrottle(False)
    assert (t.LOG_PERIOD_S, t.LOG_STEP, t.TERMINAL_PERIOD_S) == (5.0, 0.1, 0.2)
    assert t.due(0, 10, 0.0) and not t.due(1, 10, 1.0) and t.due(10, 10, 1.5) and not t.due(10, 10, 9.0)
