"""The run's bag: written as the run goes, read back by --resume.

Layout (see the package README): every recorded topic keeps its name; the sequencer adds
  /sequencer/plan         std_msgs/String, JSON, once at the start (the plan, the rig, the arguments,
                          and for a resumed run the bags and pose keys it continues from)
  /sequencer/predicted    std_msgs/String, once at the start when the plan's 1-sigma was predicted
                          (--predict, --plan planned, --plan-file): the text of <bag>.predicted.yaml,
                          which the calibration node and calibrate_bag write beside their results
                          as predicted.yaml
  /sequencer/progress     turntable_calibration_msgs/SequencerProgress, each state change
  /sequencer/capture_log  turntable_calibration_msgs/CaptureRecord, one per confirmed capture;
                          header.stamp = the image stamp. Bags written before CaptureRecord hold
                          SequencerProgress with state "captured" and the details as JSON in
                          `message`: capture_record() reads both.

Durability: chunks are small, and after every confirmed capture (and once a second) the open chunk
is closed and the file flushed, so a kill loses at most the last second of joint states; the bag is
then unindexed, and read_resume_state() reindexes it with turntable_calibration's reindex_bag (the
suite's one reindex; the original is kept as <bag>.orig.bag, like `rosbag reindex`).
"""
import collections
import json
import os
import shutil
import subprocess
import threading

import rosbag

PLAN_TOPIC = "/sequencer/plan"
PREDICTED_TOPIC = "/sequencer/predicted"
PROGRESS_TOPIC = "/sequencer/progress"
CAPTURE_LOG_TOPIC = "/sequencer/capture_log"
SWEEP_LOG_TOPIC = "/sequencer/sweep_log"
LOG_FORMAT = 1            # of the /sequencer/plan record
OLD_LOG_TYPE = "turntable_calibration_msgs/SequencerProgress"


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


class FrameGate:
    """Which frames of a continuous sweep go into the bag: a camera's frame is recorded when its
    stamp lies within [start, end] of a row that wants that camera, the end open while the row runs
    (until its "end" record: frames stamped after the move's settled stamp that arrive before the
    sequencer has it are recorded too).
    A frame that arrives before its row opens (a camera clock ahead of the turntable's) waits in a
    short queue of the camera's last `pending` frames; every other frame is counted, not recorded,
    so the memory held is bounded by `pending` frames per camera. Stamps are compared as they are
    (SweepRecord: the turntable host's time against the frames' stamps). Thread-safe."""

    def __init__(self, cameras, pending=3):
        self._lock = threading.Lock()
        self._windows = {c: [] for c in cameras}   # [start, end or None] (rospy Time)
        self._pending = {c: collections.deque(maxlen=pending) for c in cameras}
        self.received = collections.Counter()
        self.recorded = collections.Counter()

    def _inside(self, camera, stamp):
        return any(w[0] <= stamp and (w[1] is None or stamp <= w[1]) for w in self._windows[camera])

    def offer(self, camera, stamp, item):
        """A frame received: True when it is to be recorded now; else it is held (pending)."""
        with self._lock:
            self.received[camera] += 1
            if self._inside(camera, stamp):
                self.recorded[camera] += 1
                return True
            self._pending[camera].append((stamp, item))
            return False

    def open(self, cameras, start):
        """A row opens at `start` for `cameras`: returns the held frames now inside it (to record)."""
        out = []
        with self._lock:
            for c in cameras:
                self._windows[c].append([start, None])
                keep = collections.deque(maxlen=self._pending[c].maxlen)
                for stamp, item in self._pending[c]:
                    if self._inside(c, stamp):
                        self.recorded[c] += 1
                        out.append(item)
                    else:
                        keep.append((stamp, item))
                self._pending[c] = keep
        return out

    def close(self, cameras, end):
        """The open row of `cameras` ends at `end` (frames stamped up to it still arrive and count)."""
        with self._lock:
            for c in cameras:
                for w in self._windows[c]:
                    if w[1] is None:
                        w[1] = end

    def not_recorded(self):
        """{camera: frames received but not recorded}."""
        with self._lock:
            return {c: self.received[c] - self.recorded[c] for c in self._windows}


def sweep_record(msg):
    """The dict of one SweepRecord: state, segment, cameras, row_index, row_count, key, plan_digest,
    axis, from (outer, inner), to (outer, inner), speed, start, end (s), elapsed, remaining."""
    return {"state": msg.state, "segment": msg.segment, "cameras": list(msg.cameras), "row_index": msg.row_index,
            "row_count": msg.row_count, "key": msg.key, "plan_digest": msg.plan_digest, "axis": msg.axis,
            "from": (msg.from_outer, msg.from_inner), "to": (msg.to_outer, msg.to_inner), "speed": msg.speed,
            "start": msg.start.to_sec(), "end": msg.end.to_sec(), "stamp": msg.header.stamp.to_sec(),
            "elapsed": msg.elapsed, "remaining": msg.remaining}


def reindex_helper():
    """The path of turntable_calibration's reindex_bag (the one reindex of damaged bags)."""
    import roslib.packages
    try:
        path = roslib.packages.find_node("turntable_calibration", "reindex_bag")
    except Exception as e:  # noqa: BLE001 - rospkg raises assorted errors for a missing package
        raise ResumeError("the reindex helper turntable_calibration/reindex_bag cannot be found: %s" % e)
    if not path:
        raise ResumeError("the reindex helper turntable_calibration/reindex_bag is not installed")
    return path[0]


def reindex_copy(damaged, repaired):
    """Runs `reindex_bag DAMAGED REPAIRED` (argv, no shell); DAMAGED is not modified."""
    p = subprocess.run([reindex_helper(), damaged, repaired], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True)
    if p.returncode != 0:
        raise ResumeError(p.stderr.strip() or "reindex_bag failed with exit code %d" % p.returncode)


def _open_readable(path):
    """Opens a bag for reading. A damaged one (unindexed: a kill; truncated: an interrupted copy) is
    moved to <stem>.orig.bag and its reindexed copy takes its place."""
    if not os.path.isfile(path):
        raise ResumeError("%s: no such bag" % path)
    if os.path.getsize(path) == 0:
        raise ResumeError("%s: the bag is empty (0 bytes)" % path)
    with open(path, "rb") as f:
        if f.read(13) != b"#ROSBAG V2.0\n":
            raise ResumeError("%s: not a ROS bag (format 2.0): its first line is not '#ROSBAG V2.0'" % path)
    try:
        return rosbag.Bag(path, "r"), False
    except Exception:  # noqa: BLE001 - unindexed, truncated: rosbag raises assorted errors
        pass
    backup = os.path.splitext(path)[0] + ".orig.bag"
    if not os.path.exists(backup):
        shutil.copyfile(path, backup)
    try:
        reindex_copy(backup, path)
        return rosbag.Bag(path, "r"), True
    except Exception as e:  # noqa: BLE001
        raise ResumeError("%s: damaged and could not be reindexed: %s (original kept as %s)" % (path, e, backup))


def capture_record(msg):
    """The dict of one capture-log message: a CaptureRecord, or the old SequencerProgress with
    state "captured" and JSON details (None for its other states). Keys: pose_index, pose_count,
    camera, segment, outer, inner (planned), image_stamp (s), image_stamp_ns, key, pose_id,
    plan_digest, image_seq, triggered, measured_outer, measured_inner, settle_stamp_ns, attempts."""
    if msg._type == OLD_LOG_TYPE:
        if msg.state != "captured":
            return None
        try:
            rec = json.loads(msg.message) if msg.message else {}
        except ValueError:
            rec = {}
    else:
        rec = {"key": msg.key, "pose_id": msg.pose_id, "plan_digest": msg.plan_digest,
               "image_seq": msg.image_seq, "image_stamp_ns": msg.header.stamp.to_nsec(),
               "triggered": msg.triggered, "measured_outer": msg.measured_outer,
               "measured_inner": msg.measured_inner, "settle_stamp_ns": msg.settle_stamp.to_nsec(),
               "attempts": msg.attempts}
    rec.update({"pose_index": msg.pose_index, "pose_count": msg.pose_count, "camera": msg.camera,
                "segment": msg.segment, "outer": msg.outer, "inner": msg.inner,
                "image_stamp": msg.header.stamp.to_sec()})
    return rec


def read_capture_log(path, sweeps=None):
    """(plan record dict or None, [capture record dicts], reindexed?) of a sequencer bag; the
    records as capture_record() gives them. `sweeps`, a list, receives the sweep log's records
    (sweep_record())."""
    bag, reindexed = _open_readable(path)
    plan, captures = None, []
    try:
        for topic, msg, _ in bag.read_messages(topics=[PLAN_TOPIC, CAPTURE_LOG_TOPIC, SWEEP_LOG_TOPIC]):
            if topic == SWEEP_LOG_TOPIC:
                if sweeps is not None:
                    sweeps.append(sweep_record(msg))
                continue
            if topic == PLAN_TOPIC and plan is None:
                try:
                    plan = json.loads(msg.data)
                except ValueError as e:
                    raise ResumeError("%s: %s is not valid JSON: %s" % (path, PLAN_TOPIC, e))
            elif topic == CAPTURE_LOG_TOPIC:
                rec = capture_record(msg)
                if rec is not None:
                    captures.append(rec)
    finally:
        bag.close()
    return plan, captures, reindexed


def read_resume_state(path):
    """What --resume needs: (plan record, set of the keys of the poses captured and the rows swept
    to their "end", reindexed?)."""
    sweeps = []
    plan, captures, reindexed = read_capture_log(path, sweeps)
    if plan is None:
        raise ResumeError("%s: no %s record: not a bag written by the capture sequencer" % (path, PLAN_TOPIC))
    done = set(plan.get("already_captured", []))
    for c in captures:
        if "key" in c:
            done.add(c["key"])
    done.update(r["key"] for r in sweeps if r["state"] == "end")
    return plan, done, reindexed


def next_resume_path(path):
    """<stem>.resume1.bag, <stem>.resume2.bag, ... beside the given bag (first unused)."""
    stem = os.path.splitext(os.path.abspath(path))[0]
    base = os.path.join(os.path.dirname(stem), os.path.basename(stem).split(".resume")[0])
    k = 1
    while os.path.exists("%s.resume%d.bag" % (base, k)):
        k += 1
    return "%s.resume%d.bag" % (base, k)
