"""The run's bag: written as the run goes, read back by --resume.

Layout (see the package README): every recorded topic keeps its name; the sequencer adds
  /sequencer/plan         std_msgs/String, JSON, once at the start (the plan, the rig, the arguments,
                          and for a resumed run the bags and pose keys it continues from)
  /sequencer/progress     turntable_calibration_msgs/SequencerProgress, each state change
  /sequencer/capture_log  turntable_calibration_msgs/SequencerProgress with state "captured", one per
                          confirmed capture; header.stamp = the image stamp, message = JSON details

Durability: chunks are small, and after every confirmed capture (and once a second) the open chunk
is closed and the file flushed, so a kill loses at most the last second of joint states; the bag is
then unindexed, and read_resume_state() reindexes it (keeping a copy <bag>.orig.bag, like
`rosbag reindex`).
"""
import json
import os
import shutil
import threading

import rosbag

PLAN_TOPIC = "/sequencer/plan"
PROGRESS_TOPIC = "/sequencer/progress"
CAPTURE_LOG_TOPIC = "/sequencer/capture_log"
LOG_FORMAT = 1


class ResumeError(RuntimeError):
    """The bag given to --resume cannot be used; the message says why."""


class BagRecorder:
    """A rosbag.Bag shared by callback threads, flushed to disk regularly and after each capture."""

    def __init__(self, path, chunk_threshold=64 * 1024, flush_period=1.0):
        self.path = path
        self._lock = threading.Lock()
        self._bag = rosbag.Bag(path, "w", chunk_threshold=chunk_threshold)
        self._dirty = False
        self._closed = False
        self._stop = threading.Event()
        self._flusher = threading.Thread(target=self._flush_loop, args=(flush_period,), daemon=True)
        self._flusher.start()

    def _sync(self, fsync=False):
        self._bag.flush()               # closes the open chunk (writes its header and index records)
        self._bag._file.flush()         # noqa: SLF001 - rosbag keeps the file object private
        if fsync:
            os.fsync(self._bag._file.fileno())  # noqa: SLF001
        self._dirty = False

    def _flush_loop(self, period):
        while not self._stop.wait(period):
            with self._lock:
                if not self._closed and self._dirty:
                    self._sync()

    def write(self, topic, msg, t, durable=False):
        with self._lock:
            if self._closed:
                return
            self._bag.write(topic, msg, t)
            self._dirty = True
            if durable:
                self._sync(fsync=True)

    def close(self):
        self._stop.set()
        with self._lock:
            if not self._closed:
                self._closed = True
                self._bag.close()


def _open_readable(path):
    """Opens a bag for reading; reindexes it in place first if a kill left it unindexed."""
    if not os.path.isfile(path):
        raise ResumeError("%s: no such bag" % path)
    if os.path.getsize(path) == 0:
        raise ResumeError("%s: the bag is empty (0 bytes)" % path)
    try:
        return rosbag.Bag(path, "r"), False
    except rosbag.ROSBagUnindexedException:
        pass
    except rosbag.ROSBagException as e:
        raise ResumeError("%s: not a readable bag: %s" % (path, e))
    except Exception as e:  # noqa: BLE001 - rosbag raises assorted errors on corrupt files
        raise ResumeError("%s: not a readable bag: %s" % (path, e))
    backup = os.path.splitext(path)[0] + ".orig.bag"
    if not os.path.exists(backup):
        shutil.copyfile(path, backup)
    try:
        with rosbag.Bag(path, "a", allow_unindexed=True) as b:
            for _ in b.reindex():
                pass
        return rosbag.Bag(path, "r"), True
    except Exception as e:  # noqa: BLE001
        raise ResumeError("%s: unindexed and could not be reindexed: %s (original kept as %s)"
                          % (path, e, backup))


def read_capture_log(path):
    """(plan record dict or None, [capture record dicts], reindexed?) of a sequencer bag.

    Each capture record holds the typed fields of the capture_log message (pose_index, camera,
    segment, outer, inner, image_stamp) merged with its JSON details."""
    bag, reindexed = _open_readable(path)
    plan, captures = None, []
    try:
        for topic, msg, _ in bag.read_messages(topics=[PLAN_TOPIC, CAPTURE_LOG_TOPIC]):
            if topic == PLAN_TOPIC and plan is None:
                try:
                    plan = json.loads(msg.data)
                except ValueError as e:
                    raise ResumeError("%s: %s is not valid JSON: %s" % (path, PLAN_TOPIC, e))
            elif topic == CAPTURE_LOG_TOPIC and msg.state == "captured":
                try:
                    rec = json.loads(msg.message) if msg.message else {}
                except ValueError:
                    rec = {}
                rec.update({"pose_index": msg.pose_index, "camera": msg.camera, "segment": msg.segment,
                            "outer": msg.outer, "inner": msg.inner,
                            "image_stamp": msg.header.stamp.to_sec()})
                captures.append(rec)
    finally:
        bag.close()
    return plan, captures, reindexed


def read_resume_state(path):
    """What --resume needs: (plan record, set of captured pose keys, reindexed?)."""
    plan, captures, reindexed = read_capture_log(path)
    if plan is None:
        raise ResumeError("%s: no %s record: not a bag written by the capture sequencer" % (path, PLAN_TOPIC))
    done = set(plan.get("already_captured", []))
    for c in captures:
        if "key" in c:
            done.add(c["key"])
    return plan, done, reindexed


def next_resume_path(path):
    """<stem>.resume1.bag, <stem>.resume2.bag, ... beside the given bag (first unused)."""
    stem = os.path.splitext(os.path.abspath(path))[0]
    base = os.path.join(os.path.dirname(stem), os.path.basename(stem).split(".resume")[0])
    k = 1
    while os.path.exists("%s.resume%d.bag" % (base, k)):
        k += 1
    return "%s.resume%d.bag" % (base, k)
