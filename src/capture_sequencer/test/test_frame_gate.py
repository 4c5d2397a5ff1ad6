"""Unit tests (no ROS master) of the continuous sweep's frame gate (capture_sequencer.bagio.FrameGate):
a camera's frames are recorded only within the rows that want it, a frame that arrives just before
its row opens is kept for it, every other frame is counted, and the memory held stays bounded."""
from capture_sequencer.bagio import FrameGate


def test_frames_recorded_only_within_the_rows_that_want_the_camera():
    g = FrameGate(["cam0", "cam1"], pending=3)
    assert not g.offer("cam0", 0.9, "a")            # before any row: held, not recorded
    assert g.open(["cam0"], 1.0) == []               # stamped before the row: not for it
    assert g.offer("cam0", 1.1, "b") and not g.offer("cam1", 1.1, "x")   # cam1 is not wanted by this row
    g.close(["cam0"], 2.0)
    assert g.offer("cam0", 1.95, "late")             # stamped inside, arrived after the end: recorded
    assert not g.offer("cam0", 2.05, "c")            # after the end
    assert g.not_recorded() == {"cam0": 2, "cam1": 1}


def test_a_frame_stamped_in_the_row_before_it_opens_is_kept_and_the_queue_is_bounded():
    g = FrameGate(["cam0"], pending=2)
    for k, t in enumerate((0.1, 0.2, 0.3, 0.45)):   # a camera clock ahead: stamps past the row's start
        assert not g.offer("cam0", t, k)
    assert g.open(["cam0"], 0.25) == [2, 3]          # the last 2 held, both stamped in the row
    assert g.offer("cam0", 0.5, 4)
    assert g.not_recorded() == {"cam0": 2}           # 0.1 and 0.2: before the row
    assert len(g._pending["cam0"]) <= 2              # noqa: SLF001 - the bound on what is held
