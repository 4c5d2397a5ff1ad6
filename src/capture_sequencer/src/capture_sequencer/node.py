"""The sequencer node: drives /turntable/move and the camera triggers over the planned grid,
records the run to a bag as it goes, reports progress. See the package README for the interface.

A continuous plan (Plan.rows, issue 32) is driven row by row: the move to the row's approach at
full speed and settled, a SweepRecord "start" on /sequencer/sweep_log, the move to its depart with
the swept axis at the row's speed, then "end" (a failed move: "aborted"); the free-running cameras
stream throughout and no capture is called.

Exit codes: 0 done; 1 stopped on a failed pose (the message names the pose and prints the command
that resumes); 2 bad arguments / rig description / resume bag; 3 the turntable action server is
not available; 4 --dry-run: the plan cannot be predicted (the predictor failed or its answer is not
usable: the reason is printed; a run without --dry-run drives such a plan with a warning); 130
interrupted (Ctrl-C / SIGTERM).
"""
import argparse
import collections
import json
import math
import os
import shlex
import sys
import threading
import time

from sweep_planner.plan_choice import plan_from_options
from sweep_planner.planning import PlanningError, coverage_stats, format_plan
from sweep_planner.rig import ConfigError, load_rig

from . import bagio, plan_options

EXIT_OK, EXIT_STOPPED, EXIT_USAGE, EXIT_NO_SERVER, EXIT_NOT_PREDICTED, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130
CANCEL_WAIT_S = 10.0  # seconds a cancelled move's goal is given to end before the next one is sent


def build_parser():
    p = argparse.ArgumentParser(
        prog="rosrun capture_sequencer sequencer",
        description="Plan the turntable grid, then move / settle / capture at every pose, "
                    "recording the whole run to a bag as it goes.")
    plan_options.add_plan_arguments(p)  # --plan, --plan-file, --target-*, --max-poses, --calibration, ...
    p.add_argument("--predict", action="store_true",
                   help="print (and write beside the bag as <bag>.predicted.yaml) the predicted 1-sigma of "
                        "the plan; always on for --plan planned and --plan-file")
    p.add_argument("--rig", required=True, help="nominal rig description (e.g. config/rig_nominal.yaml)")
    p.add_argument("--bag", help="bag to write (must not exist); with --resume the default is "
                                 "<stem>.resumeN.bag beside the resumed bag")
    p.add_argument("--resume", metavar="BAG", help="continue the run recorded in BAG: poses captured there "
                                                  "(and in the runs it resumed) are skipped")
    p.add_argument("--dry-run", action="store_true", help="print the plan and exit (no ROS needed)")
    p.add_argument("--cameras", help="comma-separated subset of the rig's cameras to plan for")
    p.add_argument("--limit", type=int, default=0,
                   help="only the first N poses (a continuous plan: rows) of the plan (0 = all)")
    p.add_argument("--action", default="/turntable/move", help="MoveTurntable action (default %(default)s)")
    p.add_argument("--retries", type=int, default=3,
                   help="attempts per step (move, capture) before stopping (default %(default)s)")
    p.add_argument("--retry-delay", type=float, default=1.0, help="seconds between attempts (default %(default)s)")
    p.add_argument("--move-timeout", type=float, default=120.0,
                   help="seconds to wait for a move to settle (default %(default)s)")
    p.add_argument("--capture-timeout", type=float, default=10.0,
                   help="seconds for /camN/capture to answer, or for a free-running camera's frame "
                        "after the settle (default %(default)s)")
    p.add_argument("--image-timeout", type=float, default=5.0,
                   help="seconds for the captured image to arrive on /camN/image_raw (default %(default)s)")
    p.add_argument("--wait-servers", type=float, default=30.0,
                   help="seconds to wait for the action server at start (default %(default)s)")
    p.add_argument("--post-capture-margin", type=float, default=0.0,
                   help="seconds after an image's stamp (the start of its exposure, ROS time) before the next "
                        "move is commanded, so that the exposure and the joint states that witness it end before "
                        "the turntable moves again (the pairing never uses later samples). 0 (default) suffices "
                        "when the capture answers after the exposure (triggered cameras, frames that arrive after "
                        "their exposure); set it to the exposure time when a camera's stamp can come earlier")
    p.add_argument("--angle-tolerance-deg", type=float, default=0.1,
                   help="settled angles must be within this of the planned ones (default %(default)s)")
    p.add_argument("--no-trigger", default="",
                   help="comma-separated cameras to treat as free-running (overrides the rig's trigger)")
    p.add_argument("--no-pause", action="store_true",
                   help="do not wait for the operator between segments (board placements)")
    return p


def resume_command(argv_args, bag_path):
    """The command that resumes: the same arguments, without --bag/--resume/--dry-run, plus --resume."""
    out, skip = [], False
    for a in argv_args:
        if skip:
            skip = False
            continue
        if a in ("--bag", "--resume"):
            skip = True
            continue
        if a.startswith("--bag=") or a.startswith("--resume=") or a == "--dry-run":
            continue
        out.append(a)
    # make a relative rig path absolute so the command works from anywhere
    for i, a in enumerate(out):
        if a == "--rig" and i + 1 < len(out):
            out[i + 1] = os.path.abspath(out[i + 1])
        elif a.startswith("--rig="):
            out[i] = "--rig=" + os.path.abspath(a[len("--rig="):])
    return " ".join(shlex.quote(x) for x in ["rosrun", "capture_sequencer", "sequencer"] + out
                    + ["--resume", os.path.abspath(bag_path)])


def fmt_duration(s):
    s = int(round(max(0.0, s)))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return "%d:%02d:%02d" % (h, m, sec) if h else "%d:%02d" % (m, sec)


class Console:
    """The sweep's progress bar and messages on stdout (turntable_calibration_py.progress: redrawn in
    place on a terminal; in a log a line at the start, at most one per 5 s and 10 %, the last one)."""

    def __init__(self, stream=None):
        from turntable_calibration_py.progress import ProgressLine
        self.line = ProgressLine(stream or sys.stdout)

    def bar(self, k, n, text, elapsed, remaining, unit="pose"):
        width = 30
        filled = int(round(width * k / float(max(n, 1))))
        self.line.show(k, n, "[%s%s] %s %d of %d | %s | elapsed %s | left %s" % (
            "#" * filled, "-" * (width - filled), unit, k, n, text, fmt_duration(elapsed),
            "?" if remaining is None else "~" + fmt_duration(remaining)), elapsed)

    def say(self, text):
        self.line.say(text)


class StepFailed(Exception):
    """A step failed; `stamp` (rospy Time or None): when the move ended, if the driver said."""

    def __init__(self, message, stamp=None):
        Exception.__init__(self, message)
        self.stamp = stamp


class ImageWatch:
    """Headers of recent frames of one camera, to confirm a capture arrived."""

    def __init__(self):
        self.cond = threading.Condition()
        self.frames = collections.deque(maxlen=500)  # (stamp, seq)

    def add(self, stamp, seq):
        with self.cond:
            self.frames.append((stamp, seq))
            self.cond.notify_all()

    def wait(self, predicate, timeout):
        deadline = time.time() + timeout
        with self.cond:
            while True:
                for f in self.frames:
                    if predicate(f):
                        return f
                left = deadline - time.time()
                if left <= 0:
                    return None
                self.cond.wait(min(left, 0.1))


def call_with_timeout(fn, timeout):
    """Runs fn() in a daemon thread; returns its result, raises its exception, or TimeoutError."""
    box = {}

    def run():
        try:
            box["r"] = fn()
        except Exception as e:  # noqa: BLE001
            box["e"] = e

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout)
    if t.is_alive():
        raise TimeoutError("no answer within %.1f s" % timeout)
    if "e" in box:
        raise box["e"]
    return box["r"]


def drain_publishers(publishers, timeout=3.0, grace=0.2):
    """Waits (bounded) until the messages queued on every connection of `publishers` have been
    handed to their sockets. rospy sends a queued publisher's messages from a thread of its own,
    so a node that shuts down right after its last publish can lose it: the calibration node then
    never hears the sweep's "done" and never solves (seen on a loaded machine)."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        pending = 0
        for pub in publishers:
            for conn in list(getattr(pub.impl, "connections", [])):
                pending += len(getattr(conn, "_queue", ()))
        if not pending:
            break
        time.sleep(0.02)
    time.sleep(grace)  # the dispatch thread takes the whole queue before it writes it


def connect_turntable(rospy, action, wait_s):
    """actionlib's plain ActionClient of the driver's move action, each goal followed through its own
    handle (move_turntable). The SimpleActionClient keeps one "current" handle and assigns it only
    after the goal has been published, so when the server's first status of a new goal is handled
    before that assignment (a loaded machine, the bag writer holding the GIL) it logs "[ERROR] Got a
    transition callback on a goal handle that we're not tracking" and drops the transition.
    Returns the client, or None when no server answered within wait_s."""
    import actionlib
    from turntable_calibration_msgs.msg import MoveTurntableAction
    client = actionlib.ActionClient(action, MoveTurntableAction)
    deadline = time.time() + wait_s
    while time.time() < deadline and not rospy.is_shutdown():
        if client.wait_for_server(rospy.Duration(0.2)):
            return client
    return None


def move_turntable(rospy, client, outer, inner, timeout, outer_velocity=0.0, inner_velocity=0.0):
    """One move of the driver's action to (outer, inner) rad, each axis no faster than its velocity
    (rad/s; 0 = the driver's max_velocity); its result, or StepFailed saying why (no settle within
    `timeout` s: the goal is cancelled; the driver's refusal; non-finite angles)."""
    from actionlib import CommState, GoalStatus
    from turntable_calibration_msgs.msg import MoveTurntableGoal
    done = threading.Event()

    def on_transition(gh):  # this goal's own handle: called from actionlib's threads
        if gh.get_comm_state() == CommState.DONE:
            done.set()

    gh = client.send_goal(MoveTurntableGoal(outer=outer, inner=inner, outer_velocity=outer_velocity,
                                            inner_velocity=inner_velocity), transition_cb=on_transition)
    deadline = time.time() + timeout
    while not done.wait(0.05):
        if rospy.is_shutdown():
            gh.cancel()
            raise KeyboardInterrupt
        if time.time() > deadline:
            raise StepFailed("the turntable did not settle within %.0f s%s" % (timeout, cancel_goal(gh, done)))
    r = gh.get_result()
    if r is None:
        state = gh.get_goal_status()
        text = gh.get_goal_status_text()
        raise StepFailed("the move ended without a result (action state %s%s)"
                         % (GoalStatus.to_string(state), ": " + text if text else ""))
    if not r.success:
        raise StepFailed("the driver reports: %s" % (r.message or "move failed"),
                         r.stamp if not r.stamp.is_zero() else None)
    if not (math.isfinite(r.outer) and math.isfinite(r.inner)):
        raise StepFailed("the driver reports non-finite settled angles (%r, %r)" % (r.outer, r.inner))
    return r


def cancel_goal(gh, done, wait=CANCEL_WAIT_S):
    """Cancels a goal and waits (bounded) for its terminal state, so that a retry's goal is not
    sent while this one still moves the turntable. Returns what to add to the failure message."""
    gh.cancel()
    if done.wait(wait):
        return "; the goal was cancelled"
    return "; the goal was cancelled but the driver did not confirm within %.0f s" % wait


class Sequencer:
    def __init__(self, args, argv_args, rig, plan, bag_path, done_keys, resumed_from, console, predicted=None):
        import rospy
        from sensor_msgs.msg import CameraInfo, Image, JointState
        from std_msgs.msg import String
        from turntable_calibration_msgs.msg import CaptureRecord, SequencerProgress, SweepRecord
        self.rospy = rospy
        self.args, self.argv_args = args, argv_args
        self.rig, self.plan = rig, plan
        self.bag_path = bag_path
        self.done_keys = set(done_keys)
        self.console = console
        self.no_trigger = set(c for c in args.no_trigger.split(",") if c)
        self.poses = plan.poses()
        self.todo = [p for p in self.poses if p.key not in self.done_keys]
        self.rows = list(plan.rows)              # a continuous plan's rows (empty: stop-and-go)
        self.todo_rows = [r for r in self.rows if r.key not in self.done_keys]
        self.row_times = []
        # a continuous sweep records a camera's frames only within the rows that want it
        self.gate = bagio.FrameGate(list(rig.cameras)) if self.rows else None
        self.SequencerProgress = SequencerProgress
        self.CaptureRecord = CaptureRecord
        self.SweepRecord = SweepRecord
        self.t0 = time.time()
        self.captured_now = 0
        self.pose_times = []

        self.bag = bagio.BagRecorder(bag_path)
        self.pub_progress = rospy.Publisher("~progress", SequencerProgress, queue_size=10, latch=True)
        self.pub_log = rospy.Publisher("~capture_log", CaptureRecord, queue_size=100, latch=True)
        self.pub_sweep = rospy.Publisher("~sweep_log", SweepRecord, queue_size=100, latch=True)
        self.pub_plan = rospy.Publisher("~plan", String, queue_size=1, latch=True)
        self.pub_predicted = rospy.Publisher("~predicted", String, queue_size=1, latch=True)

        self.watch = {c: ImageWatch() for c in rig.cameras}
        from std_msgs.msg import Empty
        self.trigger_pubs = {c: rospy.Publisher(cam.trigger_topic, Empty, queue_size=1)
                             for c, cam in rig.cameras.items() if cam.trigger_topic}
        self.subs = [rospy.Subscriber("/turntable/joint_states", JointState, self._record,
                                      callback_args="/turntable/joint_states", queue_size=200)]
        for c in rig.cameras:
            self.subs.append(rospy.Subscriber("/%s/image_raw" % c, Image, self._on_image, callback_args=c,
                                              queue_size=20, buff_size=1 << 25))
            self.subs.append(rospy.Subscriber("/%s/camera_info" % c, CameraInfo, self._record,
                                              callback_args="/%s/camera_info" % c, queue_size=50))

        record = {"format": bagio.LOG_FORMAT, "plan": plan.to_dict(), "rig_file": os.path.abspath(args.rig),
                  "rig": rig.raw, "arguments": argv_args, "started_wall": time.time(),
                  "bag": os.path.abspath(bag_path), "resumed_from": resumed_from,
                  "already_captured": sorted(self.done_keys)}
        msg = String(data=json.dumps(record))
        self.bag.write(bagio.PLAN_TOPIC, msg, self._now(), durable=True)
        self.pub_plan.publish(msg)
        if predicted is not None:  # the prediction travels with the run (bag and topic)
            pm = String(data=predicted)
            self.bag.write(bagio.PREDICTED_TOPIC, pm, self._now(), durable=True)
            self.pub_predicted.publish(pm)

    # -- recording ------------------------------------------------------------------------------
    def _now(self, stamp=None):
        t = self.rospy.Time.now()
        if t.is_zero():
            t = stamp if (stamp is not None and not stamp.is_zero()) else self.rospy.Time.from_sec(time.time())
        return t

    def _record(self, msg, topic):
        stamp = getattr(getattr(msg, "header", None), "stamp", None)
        self.bag.write(topic, msg, self._now(stamp))

    def _on_image(self, msg, camera):
        topic, t = "/%s/image_raw" % camera, self._now(msg.header.stamp)
        if self.gate is None or self.gate.offer(camera, msg.header.stamp, (topic, msg, t)):
            self.bag.write(topic, msg, t)
        self.watch[camera].add(msg.header.stamp, msg.header.seq)

    # -- progress -------------------------------------------------------------------------------
    def _remaining(self):
        if self.rows:
            left = [r for r in self.todo_rows if r.key not in self.done_keys]
            if self.row_times:
                return len(left) * (sum(self.row_times) / len(self.row_times))
            return None
        left = len([p for p in self.todo if p.key not in self.done_keys])
        if not self.pose_times:
            return None
        return left * (sum(self.pose_times) / len(self.pose_times))

    def _progress_msg(self, pose, state, message, stamp=None):
        """`pose`: a Pose, or a continuous plan's SweepRow (its planned start as the angles)."""
        m = self.SequencerProgress()
        m.header.stamp = stamp if stamp is not None else self._now()
        if pose is not None:
            outer, inner = (pose.start if self.rows else (pose.outer, pose.inner))
            m.pose_index, m.camera, m.outer, m.inner, m.segment = (pose.index + 1, pose.camera, outer, inner,
                                                                   pose.segment)
        m.pose_count = len(self.rows) if self.rows else len(self.poses)
        m.elapsed = time.time() - self.t0
        r = self._remaining()
        m.remaining = -1.0 if r is None else (0.0 if state == "done" else r)
        m.state, m.message = state, message
        return m

    def progress(self, pose, state, message="", durable=False):
        m = self._progress_msg(pose, state, message)
        self.bag.write(bagio.PROGRESS_TOPIC, m, self._now(), durable=durable)
        if not self.rospy.is_shutdown():
            self.pub_progress.publish(m)
        return m

    def _bar(self, pose, what):
        k = len(self.done_keys)
        self.console.bar(k, len(self.poses), "%s %s outer %+.3f° inner %+.3f° %s" % (
            pose.segment, pose.camera, math.degrees(pose.outer), math.degrees(pose.inner), what),
            time.time() - self.t0, self._remaining())

    # -- steps ----------------------------------------------------------------------------------
    def connect(self):
        self.client = connect_turntable(self.rospy, self.args.action, self.args.wait_servers)
        return self.client is not None

    def move(self, pose):
        r = move_turntable(self.rospy, self.client, pose.outer, pose.inner, self.args.move_timeout)
        tol = math.radians(self.args.angle_tolerance_deg)
        if abs(r.outer - pose.outer) > tol or abs(r.inner - pose.inner) > tol:
            raise StepFailed("settled at outer %.4f° inner %.4f°, more than %.3f° from the plan"
                             % (math.degrees(r.outer), math.degrees(r.inner), self.args.angle_tolerance_deg))
        return r

    def capture(self, pose, settle_stamp):
        cam = pose.camera
        trigger = self.rig.cameras[cam].trigger and cam not in self.no_trigger
        watch = self.watch[cam]
        if not trigger:
            # The one choice of a streaming camera's frame: the first stamped (exposed) after the
            # settle. The calibration node and calibrate_bag use the frame this log names and no
            # other (turntable_calibration's frame_selection.h). A vendor driver's own trigger
            # (rig: trigger_service / trigger_topic) fires first; the same choice follows.
            fired = self._fire_external_trigger(cam) if cam not in self.no_trigger else False
            f = watch.wait(lambda fr: fr[0] > settle_stamp, self.args.capture_timeout)
            if f is None:
                raise StepFailed("%s camera %s: no frame on /%s/image_raw stamped after the settle (%.3f) within "
                                 "%.1f s" % ("triggered" if fired else "free-running", cam, cam,
                                             settle_stamp.to_sec(), self.args.capture_timeout))
            return f[0], f[1], fired
        from turntable_calibration_msgs.srv import Capture
        name = "/%s/capture" % cam

        def call():
            self.rospy.wait_for_service(name, timeout=self.args.capture_timeout)
            return self.rospy.ServiceProxy(name, Capture)(tag=pose.pose_id)
        try:
            resp = call_with_timeout(call, self.args.capture_timeout + 1.0)
        except TimeoutError:
            raise StepFailed("%s did not answer within %.1f s" % (name, self.args.capture_timeout))
        except self.rospy.ROSException as e:
            raise StepFailed("%s is not available (%s)" % (name, e))
        except Exception as e:  # noqa: BLE001 - ServiceException, connection errors
            raise StepFailed("%s failed: %s" % (name, e))
        if not resp.success:
            raise StepFailed("%s reports: %s" % (name, resp.message or "capture failed"))
        f = watch.wait(lambda fr: fr[0] == resp.stamp, self.args.image_timeout)
        if f is None:
            raise StepFailed("%s answered (stamp %.6f, seq %d) but that image did not arrive on /%s/image_raw "
                             "within %.1f s" % (name, resp.stamp.to_sec(), resp.seq, cam, self.args.image_timeout))
        return resp.stamp, resp.seq, True

    def _fire_external_trigger(self, cam):
        """Fires the camera driver's own trigger (std_srvs/Trigger service or std_msgs/Empty topic)
        when the rig names one; returns whether it fired."""
        c = self.rig.cameras[cam]
        if c.trigger_topic:
            from std_msgs.msg import Empty
            self.trigger_pubs[cam].publish(Empty())
            return True
        if not c.trigger_service:
            return False
        from std_srvs.srv import Trigger

        def call():
            self.rospy.wait_for_service(c.trigger_service, timeout=self.args.capture_timeout)
            return self.rospy.ServiceProxy(c.trigger_service, Trigger)()
        try:
            resp = call_with_timeout(call, self.args.capture_timeout + 1.0)
        except TimeoutError:
            raise StepFailed("%s did not answer within %.1f s" % (c.trigger_service, self.args.capture_timeout))
        except Exception as e:  # noqa: BLE001 - ROSException, ServiceException
            raise StepFailed("%s failed: %s" % (c.trigger_service, e))
        if not resp.success:
            raise StepFailed("%s reports: %s" % (c.trigger_service, resp.message or "trigger failed"))
        return True
    def wait_after_capture(self, stamp):
        """Holds the next move until ROS time passes the image stamp + --post-capture-margin. The
        capture usually answers later than that already, so this costs nothing then; a wall-clock
        cap keeps a stopped /clock from hanging the sweep."""
        margin = self.args.post_capture_margin
        if margin <= 0:
            return
        until = stamp + self.rospy.Duration.from_sec(margin)
        cap = time.time() + margin + 5.0
        while self.rospy.Time.now() < until and time.time() < cap and not self.rospy.is_shutdown():
            time.sleep(0.005)

    def attempt(self, pose, what, fn):
        """fn() tried --retries times; `pose` a Pose or a continuous plan's SweepRow."""
        last = None
        unit, count, name = (("row", len(self.rows), pose.key) if self.rows else
                             ("pose", len(self.poses), pose.pose_id))
        for k in range(1, self.args.retries + 1):
            if self.rospy.is_shutdown():
                raise KeyboardInterrupt
            try:
                return fn(), k
            except StepFailed as e:
                last = str(e)
                self.console.say("%s %d of %d (%s, %s): %s attempt %d of %d failed: %s"
                                 % (unit, pose.index + 1, count, pose.camera, pose.segment, what, k,
                                    self.args.retries, last))
                self.rospy.logwarn("%s %s: %s attempt %d failed: %s", unit, name, what, k, last)
                if k < self.args.retries:
                    time.sleep(self.args.retry_delay)
        raise StepFailed("%s failed %d times; last: %s" % (what, self.args.retries, last))

    def wait_operator(self, segment):
        from std_srvs.srv import Trigger, TriggerResponse
        text = "segment %s: %s" % (segment.name, segment.prompt or "place the board for this segment")
        m = self._progress_msg(None, "paused", text)
        m.segment = segment.name  # the placement to set up (a sim operator reads it)
        self.bag.write(bagio.PROGRESS_TOPIC, m, self._now(), durable=True)
        if not self.rospy.is_shutdown():
            self.pub_progress.publish(m)
        go = threading.Event()
        srv = self.rospy.Service("~continue", Trigger,
                                 lambda _req: (go.set(), TriggerResponse(success=True, message="continuing"))[1])
        self.console.say("PAUSED: %s\n  press Enter here, or call: rosservice call %s/continue"
                         % (text, self.rospy.get_name()))
        if sys.stdin is not None and sys.stdin.isatty():
            threading.Thread(target=lambda: (sys.stdin.readline(), go.set()), daemon=True).start()
        while not go.wait(0.1):
            if self.rospy.is_shutdown():
                srv.shutdown()
                raise KeyboardInterrupt
        srv.shutdown()

    # -- the run --------------------------------------------------------------------------------
    def stop_message(self, pose, why):
        if pose is None:
            where = "start"
        elif self.rows:
            where = ("row %d of %d (%s, camera %s, %s from %+.3f°/%+.3f° to %+.3f°/%+.3f° at %.3f°/s)"
                     % (pose.index + 1, len(self.rows), pose.segment, pose.camera, pose.axis,
                        math.degrees(pose.start[0]), math.degrees(pose.start[1]), math.degrees(pose.end[0]),
                        math.degrees(pose.end[1]), math.degrees(pose.speed)))
        else:
            where = ("pose %d of %d (%s, camera %s, outer %+.3f°, inner %+.3f°)"
                     % (pose.index + 1, len(self.poses), pose.segment, pose.camera, math.degrees(pose.outer),
                        math.degrees(pose.inner)))
        done, total, what = ((len([r for r in self.rows if r.key in self.done_keys]), len(self.rows), "rows swept")
                             if self.rows else (len(self.done_keys), len(self.poses), "poses captured"))
        return ("STOPPED at %s: %s\n  %d of %d %s; the bag so far is %s\n  to resume:\n    %s"
                % (where, why, done, total, what, self.bag_path, resume_command(self.argv_args, self.bag_path)))

    def run(self):
        pose = None
        try:
            if self.rows:
                self.console.say("sequencer: plan %s, %d rows swept continuously (%d already swept), bag %s"
                                 % (self.plan.kind, len(self.rows), len(self.rows) - len(self.todo_rows),
                                    self.bag_path))
            else:
                self.console.say("sequencer: plan %s, %d poses (%d already captured), bag %s"
                                 % (self.plan.kind, len(self.poses), len(self.poses) - len(self.todo),
                                    self.bag_path))
            if not self.connect():
                msg = "the turntable action server %s is not available after %.0f s" % (
                    self.args.action, self.args.wait_servers)
                self.progress(None, "failed", msg, durable=True)
                self.console.say(self.stop_message(None, msg))
                return EXIT_NO_SERVER
            if self.rows:
                self.current = None
                try:
                    return self.run_rows()
                finally:
                    pose = self.current
            started_segments = set(p.segment for p in self.poses if p.key in self.done_keys)
            first_segment = self.plan.segments[0].name if self.plan.segments else None
            for seg in self.plan.segments:
                todo = [p for p in seg.poses if p.key not in self.done_keys]
                if not todo:
                    continue
                if (seg.name != first_segment and seg.name not in started_segments
                        and not self.args.no_pause):
                    self.wait_operator(seg)
                for pose in todo:
                    t_pose = time.time()
                    self.progress(pose, "moving")
                    self._bar(pose, "moving")
                    result, _ = self.attempt(pose, "move", lambda: self.move(pose))
                    self.progress(pose, "capturing")
                    self._bar(pose, "capturing")
                    (stamp, seq, triggered), attempts = self.attempt(
                        pose, "capture", lambda: self.capture(pose, result.stamp))
                    self.done_keys.add(pose.key)
                    self.captured_now += 1
                    self.pose_times.append(time.time() - t_pose)
                    self._log_capture(pose, stamp, seq, triggered, result, attempts)
                    self._bar(pose, "captured")
                    self.wait_after_capture(stamp)
                pose = None
            msg = "all %d poses captured" % len(self.poses)
            self.progress(None, "done", msg, durable=True)
            self.console.say("DONE: %s in %s; bag %s" % (msg, fmt_duration(time.time() - self.t0), self.bag_path))
            return EXIT_OK
        except StepFailed as e:
            msg = self.stop_message(pose, str(e))
            self.progress(pose, "failed", str(e), durable=True)
            self.console.say(msg)
            self.rospy.logerr(msg)
            return EXIT_STOPPED
        except KeyboardInterrupt:
            msg = self.stop_message(pose, "interrupted")
            self.bag.write(bagio.PROGRESS_TOPIC, self._progress_msg(pose, "failed", "interrupted"), self._now(),
                           durable=True)
            self.console.say(msg)
            return EXIT_INTERRUPTED
        finally:
            for s in self.subs:
                s.unregister()
            self.bag.close()

    # -- a continuous plan ----------------------------------------------------------------------
    def run_rows(self):
        """The rows of a continuous plan, in order (resumed: those without an "end" record); an
        operator's pause before each later segment, as for poses. Returns the exit code."""
        started = set(r.segment for r in self.rows if r.key in self.done_keys)
        first = self.rows[0].segment
        prompts = {s.name: s for s in self.plan.segments}
        segment = None
        for row in self.todo_rows:
            self.current = row
            if row.segment != segment:
                segment = row.segment
                if segment != first and segment not in started and not self.args.no_pause:
                    seg = prompts.get(segment)
                    self.wait_operator(seg if seg is not None else _Segment(segment, ""))
                started.add(segment)
            t_row = time.time()
            self.attempt(row, "sweep", lambda: self.sweep_row(row))
            self.done_keys.add(row.key)
            self.row_times.append(time.time() - t_row)
            self._row_bar(row, "swept")
        self.current = None
        skipped = self.gate.not_recorded()
        msg = "all %d rows swept; frames not recorded (outside the rows that want them): %s" % (
            len(self.rows), ", ".join("%s %d" % (c, n) for c, n in sorted(skipped.items())) or "none")
        self.progress(None, "done", msg, durable=True)
        self.console.say("DONE: %s in %s; bag %s" % (msg, fmt_duration(time.time() - self.t0), self.bag_path))
        return EXIT_OK

    def sweep_row(self, row):
        """One attempt at a row: to its approach at full speed and settled, "start", the row's move to
        its depart at row.speed on the swept axis (the other axis stands still), "end"; a failed row
        move: "aborted" (with the time it ended), then StepFailed."""
        self.progress(row, "moving")
        self._row_bar(row, "to the row's start")
        self.move_to(row.approach, self.args.move_timeout)
        k = 0 if row.axis == "outer" else 1
        speeds = [0.0, 0.0]
        speeds[k] = row.speed
        start = self.rospy.Time.now()
        for item in self.gate.open(row.wanted, start):   # frames already here, stamped from start on
            self.bag.write(*item)
        self._sweep_record(row, "start", start, None)
        self.progress(row, "sweeping")
        self._row_bar(row, "sweeping at %.3f°/s" % math.degrees(row.speed))
        # the row's own time on top of the timeout of an ordinary move
        timeout = self.args.move_timeout + abs(row.depart[k] - row.approach[k]) / row.speed
        try:
            r = self.move_to(row.depart, timeout, speeds)
        except StepFailed as e:
            # the driver's stamp of the move's end; a goal refused before any motion carries the
            # last sample before the goal: then the row ended now
            end = e.stamp if e.stamp is not None and e.stamp >= start else self.rospy.Time.now()
            self.gate.close(row.wanted, end)
            self._sweep_record(row, "aborted", start, end)
            raise
        except KeyboardInterrupt:
            end = self.rospy.Time.now()
            self.gate.close(row.wanted, end)
            self._sweep_record(row, "aborted", start, end)
            raise
        self.gate.close(row.wanted, r.stamp)
        self._sweep_record(row, "end", start, r.stamp)
        return r

    def move_to(self, target, timeout, speeds=(0.0, 0.0)):
        """A move to (outer, inner) rad at `speeds` (rad/s per axis, 0 = full), settled within the
        --angle-tolerance-deg; its result, or StepFailed."""
        r = move_turntable(self.rospy, self.client, target[0], target[1], timeout, speeds[0], speeds[1])
        tol = math.radians(self.args.angle_tolerance_deg)
        if abs(r.outer - target[0]) > tol or abs(r.inner - target[1]) > tol:
            raise StepFailed("settled at outer %.4f° inner %.4f°, more than %.3f° from the plan's %.4f°, %.4f°"
                             % (math.degrees(r.outer), math.degrees(r.inner), self.args.angle_tolerance_deg,
                                math.degrees(target[0]), math.degrees(target[1])), r.stamp)
        return r

    def _sweep_record(self, row, state, start, end):
        m = self.SweepRecord()
        m.header.stamp = self._now()
        m.header.frame_id = row.camera
        m.state, m.segment, m.cameras = state, row.segment, list(row.wanted)
        m.row_index, m.row_count, m.key, m.plan_digest = row.index + 1, len(self.rows), row.key, self.plan.digest()
        m.axis = row.axis
        m.from_outer, m.from_inner = row.start
        m.to_outer, m.to_inner = row.end
        m.speed = row.speed
        m.start = start
        if end is not None:
            m.end = end
        m.elapsed = time.time() - self.t0
        r = self._remaining()
        m.remaining = -1.0 if r is None else r
        self.bag.write(bagio.SWEEP_LOG_TOPIC, m, self._now(), durable=True)
        if not self.rospy.is_shutdown():
            self.pub_sweep.publish(m)
        return m

    def _row_bar(self, row, what):
        k = len([r for r in self.rows if r.key in self.done_keys])
        self.console.bar(k, len(self.rows), "%s %s %s %+.3f°..%+.3f° %s" % (
            row.segment, "+".join(row.wanted), row.axis, math.degrees(row.start[0 if row.axis == "outer" else 1]),
            math.degrees(row.end[0 if row.axis == "outer" else 1]), what),
            time.time() - self.t0, self._remaining(), unit="row")

    def _log_capture(self, pose, stamp, seq, triggered, result, attempts):
        p = self._progress_msg(pose, "captured", "", stamp=stamp)
        m = self.CaptureRecord()
        m.header.stamp = stamp
        m.header.frame_id = pose.camera
        m.camera, m.segment, m.pose_index, m.pose_count = pose.camera, pose.segment, pose.index + 1, len(self.poses)
        m.key, m.pose_id, m.plan_digest = pose.key, pose.pose_id, self.plan.digest()
        m.outer, m.inner = pose.outer, pose.inner
        m.measured_outer, m.measured_inner = result.outer, result.inner
        m.settle_stamp = result.stamp
        m.image_seq, m.triggered, m.attempts = int(seq), bool(triggered), int(attempts)
        m.elapsed, m.remaining = p.elapsed, p.remaining
        self.bag.write(bagio.CAPTURE_LOG_TOPIC, m, self._now(stamp), durable=True)
        if not self.rospy.is_shutdown():
            self.pub_log.publish(m)


class _Segment:
    """A segment a continuous plan's rows name without one in plan.segments: its name, no prompt."""

    def __init__(self, name, prompt):
        self.name, self.prompt = name, prompt


class _Refused(Exception):
    """A step of main refuses the run: its message, printed as 'sequencer: error: ...', and exit code."""

    def __init__(self, msg, code=EXIT_USAGE):
        Exception.__init__(self, msg)
        self.code = code


class _Run:
    """What main's steps hand on: the rig and plan chosen, the plan's prediction, the poses a resumed
    run has captured already, and the bag to record."""

    def __init__(self, chosen):
        # The rig the plan was made on (a best plan's placements: the segments the sequencer drives).
        self.rig, self.plan, self.best_plan, self.plan_messages = chosen.rig, chosen.plan, chosen.best, chosen.messages
        self.prediction, self.not_predicted = None, None
        self.done, self.resumed_from = set(), []
        self.bag_path = None


def ros_argv(argv):
    """rospy (None when it cannot be imported) and argv without ROS's remappings."""
    try:
        import rospy
        argv = rospy.myargv(argv)
    except ImportError:
        rospy = None
    return rospy, argv


def choose_plan(args):
    """The plan the options name, on the rig (raises _Refused when there is none)."""
    from sweep_planner import accuracy  # noqa: F401 (the predictor's client, loaded before planning)
    try:
        cams = [c for c in args.cameras.split(",") if c] if args.cameras else None
        return plan_from_options(load_rig(args.rig), args, cams, with_advice=args.dry_run)
    except (ConfigError, PlanningError) as e:
        raise _Refused(str(e))
    except Exception as e:  # the predictor (accuracy.PredictorError) or its answer
        raise _Refused("%s plan: %s" % (args.plan, e))


def check_run_options(args, rig):
    """--limit, --retries, --post-capture-margin and --no-trigger checked (raises _Refused)."""
    if args.limit < 0 or args.retries < 1:
        raise _Refused("--limit must be >= 0 and --retries >= 1")
    if not (args.post_capture_margin >= 0 and math.isfinite(args.post_capture_margin)):
        raise _Refused("--post-capture-margin must be a finite number of seconds >= 0")
    for c in (x for x in args.no_trigger.split(",") if x):
        if c not in rig.cameras:
            raise _Refused("--no-trigger: camera %r is not in %s" % (c, args.rig))


def check_continuous_cameras(args, rig, plan):
    """A continuous plan's cameras must stream (raises _Refused naming a triggered one): the sweep
    calls no capture; the frames of a free-running camera along a row are the images."""
    no_trigger = set(c for c in args.no_trigger.split(",") if c)
    for row in plan.rows:
        for c in row.wanted:
            if c not in rig.cameras:
                raise _Refused("continuous plan: row %d wants camera %r, which is not in %s"
                               % (row.index + 1, c, args.rig))
            cam = rig.cameras[c]
            if c in no_trigger:
                continue
            if cam.trigger or cam.trigger_service or cam.trigger_topic:
                how = ("trigger: true" if cam.trigger else "its driver's trigger %s"
                       % (cam.trigger_service or cam.trigger_topic))
                raise _Refused("continuous plan: camera %s is triggered (%s in %s), but a continuous sweep needs "
                               "free-running cameras (the frames streamed along each row are the images; no capture "
                               "is called): set the camera free-running (trigger: false, a frame rate) or give "
                               "--no-trigger %s if it streams" % (c, how, args.rig, c))


def limit_plan(plan, rig, limit):
    """--limit: the plan cut to its first `limit` poses (a continuous plan: rows), its coverage recomputed."""
    if plan.rows:
        plan.rows = plan.rows[:limit]
        return
    keep = set(p.key for p in plan.poses()[:limit])
    for s in plan.segments:
        s.poses = [p for p in s.poses if p.key in keep]
    plan.segments = [s for s in plan.segments if s.poses]
    pl = {q.name: q for q in rig.placements}
    plan.coverage = {(sg, c): coverage_stats(rig, c, pl[sg], [(p.outer, p.inner) for p in plan.poses()
                                                               if p.segment == sg and p.camera == c])
                     for (sg, c) in plan.coverage
                     if any(p.segment == sg and p.camera == c for p in plan.poses())}


def predict_run(args, run, console):
    """The plan's predicted 1-sigma into run.prediction, or why it has none into run.not_predicted."""
    from sweep_planner import accuracy
    if run.best_plan is not None and not args.limit:
        run.prediction = run.best_plan.prediction  # the core's prediction of this very plan (plan_best)
    elif args.predict or args.plan_file or args.plan in ("planned", "best"):
        try:
            run.prediction = accuracy.predict_plan(run.rig, run.plan, args.corner_sigma_px)
        except Exception as e:  # predictor missing or failed: say so, the plan itself stands
            run.not_predicted = str(e)
            console.say("predicted 1-sigma: not available (%s)" % e)
    if run.prediction is not None and not run.prediction.get("usable"):
        run.not_predicted = "; ".join(run.prediction.get("errors") or ["not usable"])


def row_seconds(rig, row, here):
    """Turntable seconds of one row as the sequencer drives it, from `here` (outer, inner): the
    move to its approach at full speed and its settle, the row's move at its speed and its settle
    (the rig description's planning.best turntable figures; the core's motion model)."""
    from sweep_planner.budget import move_seconds
    b = rig.best
    vmax, acc, settle = b["max_velocity_deg_s"], b["acceleration_deg_s2"], b["settle_s"]
    k = 0 if row.axis == "outer" else 1
    to_start = max(move_seconds(row.approach[0] - here[0], vmax, acc),
                   move_seconds(row.approach[1] - here[1], vmax, acc))
    sweep = move_seconds(row.depart[k] - row.approach[k], math.degrees(row.speed), acc)
    return to_start + settle, sweep + settle


def format_rows(plan, rig):
    """The continuous plan's rows as the sequencer drives them, and the turntable time."""
    lines = ["continuous plan %s: %d rows, digest %s" % (plan.kind, len(plan.rows), plan.digest()),
             "   row  segment  camera  cameras      axis   from (outer, inner) deg  to (outer, inner) deg    "
             "speed deg/s  run-up deg  useful s  turntable s"]
    here, total, useful = (0.0, 0.0), 0.0, 0.0
    for r in plan.rows:
        approach, sweep = row_seconds(rig, r, here)
        here = r.depart
        total += approach + sweep
        useful += r.seconds_useful()
        lines.append("  %4d  %-7s  %-6s  %-11s  %-5s  %+8.3f %+8.3f        %+8.3f %+8.3f        "
                     "%8.3f  %9.3f  %8.2f  %10.2f"
                     % (r.index + 1, r.segment, r.camera, ",".join(r.wanted), r.axis, math.degrees(r.start[0]),
                        math.degrees(r.start[1]), math.degrees(r.end[0]), math.degrees(r.end[1]),
                        math.degrees(r.speed), math.degrees(r.run_up), r.seconds_useful(), approach + sweep))
    lines.append("turntable time %.1f s (%.1f s of it along the rows' useful spans; approach at %g°/s, "
                 "%g°/s², %.2f s settle per move: the rig description's planning.best)"
                 % (total, useful, rig.best["max_velocity_deg_s"], rig.best["acceleration_deg_s2"],
                    rig.best["settle_s"]))
    return "\n".join(lines)


def print_dry_run(args, run, console):
    """--dry-run: the plan, its prediction and advice printed; the exit code."""
    from sweep_planner import accuracy
    console.say(format_rows(run.plan, run.rig) if run.plan.rows else format_plan(run.plan, run.rig))
    if run.prediction is not None and run.best_plan is None:  # a best plan's lines carry its prediction
        console.say(accuracy.format_prediction(run.prediction, args.corner_sigma_px))
    for m in run.plan_messages:
        console.say(m)
    if run.not_predicted is not None:
        sys.stderr.write("sequencer: the plan cannot be predicted: %s\n" % run.not_predicted)
        return EXIT_NOT_PREDICTED
    return EXIT_OK


def resume_state(args, run, console):
    """--resume: the poses the earlier bag captured (of this plan) into run.done, its chain into
    run.resumed_from (raises _Refused on an unreadable bag or one of another plan)."""
    try:
        prev, done, reindexed = bagio.read_resume_state(args.resume)
    except bagio.ResumeError as e:
        raise _Refused(str(e))
    if reindexed:
        console.say("resume: %s was not indexed (killed run?); reindexed it, original kept as %s"
                    % (args.resume, os.path.splitext(args.resume)[0] + ".orig.bag"))
    plan = run.plan
    # a continuous plan is its rows (its poses are the frames expected along them)
    keys = set(r.key for r in plan.rows) if plan.rows else set(p.key for p in plan.poses())
    if done and not (done & keys):
        raise _Refused("%s was recorded with a different plan (%s, digest %s): none of its %d captured poses "
                       "is in this plan (%s, digest %s)" % (args.resume, prev.get("plan", {}).get("kind"),
                                                            prev.get("plan", {}).get("digest"), len(done),
                                                            plan.kind, plan.digest()))
    run.resumed_from = [os.path.abspath(args.resume)] + list(prev.get("resumed_from", []))
    console.say("resume: %d of %d %s already %s in %s" % (len(done & keys), len(keys),
                                                        "rows" if plan.rows else "poses",
                                                        "swept" if plan.rows else "captured", args.resume))
    run.done = done & keys


def recording_path(args):
    """The bag to record: --bag, else the next of --resume (raises _Refused when there is none, it
    exists or its folder does not)."""
    bag_path = args.bag or (bagio.next_resume_path(args.resume) if args.resume else None)
    if not bag_path:
        raise _Refused("--bag FILE is required (or --resume BAG, or --dry-run)")
    if os.path.exists(bag_path):
        raise _Refused("%s exists; not overwriting a recording (choose another --bag)" % bag_path)
    if not os.path.isdir(os.path.dirname(os.path.abspath(bag_path))):
        raise _Refused("the folder of %s does not exist" % bag_path)
    return bag_path


def write_predicted_beside(args, run):
    """The prediction written beside the bag (BAG.predicted.yaml): its text, or None without one."""
    if run.prediction is None:
        return None
    from sweep_planner import accuracy
    extra = None
    if run.best_plan is not None:
        from sweep_planner import budget
        extra = budget.predicted_extra(run.best_plan)
    ppath = accuracy.write_predicted(os.path.splitext(run.bag_path)[0] + ".predicted.yaml", run.rig, run.plan,
                                     run.prediction, args.corner_sigma_px, extra=extra)
    with open(ppath) as f:
        return f.read()


def drive(rospy, args, argv_args, run, console, predicted):
    """The node: the plan driven and recorded by the Sequencer, its publishers drained; the exit code."""
    rospy.init_node("sequencer")
    seq = Sequencer(args, argv_args, run.rig, run.plan, run.bag_path, run.done, run.resumed_from, console, predicted)
    code = seq.run()
    drain_publishers([seq.pub_progress, seq.pub_log, seq.pub_plan, seq.pub_predicted])
    rospy.signal_shutdown("sequencer finished")
    return code


def main(argv=None):
    rospy, argv = ros_argv(list(sys.argv if argv is None else argv))
    argv_args = argv[1:]
    args = build_parser().parse_args(argv_args)
    console = Console()
    try:
        chosen = choose_plan(args)
        run = _Run(chosen)
        args.corner_sigma_px = chosen.corner_sigma_px
        for line in chosen.preamble:
            console.say(line)
        check_run_options(args, run.rig)
        if run.plan.rows:
            check_continuous_cameras(args, run.rig, run.plan)
        if args.limit:
            limit_plan(run.plan, run.rig, args.limit)
        predict_run(args, run, console)
        if args.dry_run:
            return print_dry_run(args, run, console)
        if run.not_predicted is not None:
            console.say("WARNING: the plan cannot be predicted (%s); it is driven all the same" % run.not_predicted)
        if args.resume:
            resume_state(args, run, console)
        run.bag_path = recording_path(args)
        if rospy is None:
            raise _Refused("rospy cannot be imported (use /usr/bin/python3)")
        predicted = write_predicted_beside(args, run)
    except _Refused as e:
        sys.stderr.write("sequencer: error: %s\n" % e)
        return e.code
    return drive(rospy, args, argv_args, run, console, predicted)
