"""The preflight's recording run: a few short moves and standstills of the turntable and a few
exposures of each camera at its first pose of the plan, recorded to a bag with one JSON event per
step on /preflight/record (the layout turntable_calibration's preflight_bag reads; see its source).

Every target is the plan's first pose or a step of `step_deg` from it along one axis, inside the
soft limits (a step that would leave them goes the other way, or is left out), so nothing goes
beyond what the sweep itself would.
"""
import json
import math
import threading
import time

from capture_sequencer import bagio
from capture_sequencer.node import StepFailed, connect_turntable, move_turntable

RECORD_TOPIC = "/preflight/record"
FORMAT = 1


class Options:
    """How long and how much (the command's options)."""

    def __init__(self, captures=8, step_deg=3.0, hold_s=6.0, quiet_s=2.0, trace_s=2.5, capture_spacing_s=0.2,
                 move_timeout=60.0, capture_timeout=10.0, steps_per_axis=3):
        self.captures, self.step_deg, self.hold_s, self.quiet_s = captures, step_deg, hold_s, quiet_s
        self.trace_s, self.capture_spacing_s = trace_s, capture_spacing_s
        self.move_timeout, self.capture_timeout = move_timeout, capture_timeout
        self.steps_per_axis = steps_per_axis


def step_targets(pose, axis, step, within_limits, count):
    """Up to `count` step targets from `pose` (outer, inner) along `axis` (0 outer, 1 inner): +step,
    -step alternately, each replaced by the other sign when it leaves the limits, left out when
    both do. Returns [(target, note)]."""
    out = []
    for k in range(count):
        sign = 1.0 if k % 2 == 0 else -1.0
        for s in (sign, -sign):
            t = list(pose)
            t[axis] += s * step
            if within_limits(t[0], t[1]):
                out.append((tuple(t), "" if s == sign else "the other way: %+g deg leaves the soft limits"
                            % math.degrees(sign * step)))
                break
    return out


class Drive:
    """Drives the rig through the preflight and records it (rospy: the driver's action, the cameras'
    capture services or streams)."""

    def __init__(self, rospy, rig, cameras, bag_path, options, log=print):
        from sensor_msgs.msg import Image, JointState
        from std_msgs.msg import String
        self.rospy, self.rig, self.cameras, self.opt, self.log = rospy, rig, cameras, options, log
        self.String = String
        self.bag = bagio.BagRecorder(bag_path)
        self.frames = {c: [] for c in cameras}  # (stamp s, arrival s) of each image received
        self.cond = threading.Condition()
        self.subs = [rospy.Subscriber("/turntable/joint_states", JointState, self._record,
                                      callback_args="/turntable/joint_states", queue_size=500)]
        for c in cameras:
            self.subs.append(rospy.Subscriber("/%s/image_raw" % c, Image, self._on_image, callback_args=c,
                                              queue_size=20, buff_size=1 << 25))
        self.proxies = {}
        self.client = None

    # -- recording -------------------------------------------------------------------------------
    def now(self):
        return self.rospy.Time.now().to_sec()

    def _record(self, msg, topic):
        self.bag.write(topic, msg, self.rospy.Time.now())

    def _on_image(self, msg, camera):
        self.bag.write("/%s/image_raw" % camera, msg, self.rospy.Time.now())
        with self.cond:
            self.frames[camera].append(msg.header.stamp.to_sec())
            self.cond.notify_all()

    def event(self, **kw):
        self.bag.write(RECORD_TOPIC, self.String(data=json.dumps(kw)), self.rospy.Time.now(), durable=True)

    def close(self):
        for s in self.subs:
            s.unregister()
        self.bag.close()

    # -- steps -----------------------------------------------------------------------------------
    def connect(self, action="/turntable/move", wait_s=30.0):
        self.client = connect_turntable(self.rospy, action, wait_s)
        if self.client is None:
            raise StepFailed("no turntable move action at %s within %.0f s: is the driver running?" % (action, wait_s))

    def move(self, purpose, target, frm=None, axis=""):
        sent = self.now()
        ev = dict(event="move", purpose=purpose, axis=axis, target=list(target), sent=sent,
                  **({"from": list(frm)} if frm is not None else {}))
        try:
            r = move_turntable(self.rospy, self.client, target[0], target[1], self.opt.move_timeout)
        except StepFailed as e:
            self.event(success=False, message=str(e), **ev)
            raise StepFailed("move to outer %.3f° inner %.3f°: %s" % (math.degrees(target[0]), math.degrees(target[1]), e))
        self.event(success=True, message=r.message, settle_stamp=r.stamp.to_sec(), settle_time=r.settle_time,
                   reached=[r.outer, r.inner], **ev)
        return r

    def wait(self, seconds):
        end = time.time() + seconds
        while time.time() < end and not self.rospy.is_shutdown():
            time.sleep(min(0.05, max(end - time.time(), 0.0)))

    def hold(self, seconds):
        start = self.now()
        self.wait(seconds)
        self.event(event="hold", start=start, end=self.now())

    def _proxy(self, camera):
        from turntable_calibration_msgs.srv import Capture
        name = "/%s/capture" % camera
        if camera not in self.proxies:
            self.rospy.wait_for_service(name, timeout=self.opt.capture_timeout)
            self.proxies[camera] = self.rospy.ServiceProxy(name, Capture, persistent=True)
        return self.proxies[camera]

    def _wait_frame(self, camera, predicate, timeout):
        deadline = time.time() + timeout
        with self.cond:
            while True:
                hit = [s for s in self.frames[camera] if predicate(s)]
                if hit:
                    return hit[0]
                left = deadline - time.time()
                if left <= 0 or self.rospy.is_shutdown():
                    return None
                self.cond.wait(min(left, 0.1))

    def capture(self, camera, pose):
        """One exposure: the capture service (its sending and answer bracket the camera's clock), or
        for a camera without one (rig: trigger false) the next frame it streams."""
        ev = dict(event="capture", camera=camera, pose=list(pose))
        cam = self.rig.cameras[camera]
        if not cam.trigger:
            after = self.now()
            s = self._wait_frame(camera, lambda st: st > after, self.opt.capture_timeout)
            if s is None:
                self.event(success=False, message="no frame on /%s/image_raw within %.0f s"
                           % (camera, self.opt.capture_timeout), sent=None, answered=None, stamp=None, **ev)
            else:
                self.event(success=True, message="streamed", sent=None, answered=None, stamp=s, **ev)
            return
        try:
            proxy = self._proxy(camera)
            sent = self.now()
            resp = proxy(tag="preflight")
            answered = self.now()
        except Exception as e:  # noqa: BLE001 - ROSException (no service), ServiceException
            self.proxies.pop(camera, None)
            self.event(success=False, message="/%s/capture: %s" % (camera, e), sent=None, answered=None, stamp=None,
                       **ev)
            return
        if not resp.success:
            self.event(success=False, message="/%s/capture reports: %s" % (camera, resp.message), sent=sent,
                       answered=answered, stamp=None, **ev)
            return
        stamp = resp.stamp.to_sec()
        if self._wait_frame(camera, lambda st: abs(st - stamp) < 1e-6, self.opt.capture_timeout) is None:
            self.event(success=False, message="/%s/capture answered (stamp %.6f) but the image did not arrive within "
                       "%.0f s" % (camera, stamp, self.opt.capture_timeout), sent=sent, answered=answered, stamp=stamp,
                       **ev)
            return
        self.event(success=True, message=resp.message, sent=sent, answered=answered, stamp=stamp, **ev)

    def captures(self, camera, pose):
        for _ in range(self.opt.captures):
            self.capture(camera, pose)
            self.wait(self.opt.capture_spacing_s)

    def try_move(self, purpose, target, frm=None, axis=""):
        """A move whose failure is recorded and reported, not raised: the preflight goes on with what
        it can still measure (a driver that cannot settle is one of its findings)."""
        try:
            return self.move(purpose, target, frm, axis)
        except StepFailed as e:
            self.log("[preflight] %s" % e)
            return None

    def run(self, first_poses, within_limits):
        """first_poses: {camera: (outer, inner)} in the order to visit. A move that fails is recorded
        and the rest goes on where it can (the bag keeps everything)."""
        o = self.opt
        self.event(event="start", format=FORMAT, cameras=list(self.cameras),
                   first_poses={c: list(p) for c, p in first_poses.items()}, options=vars(o))
        for c, p in first_poses.items():
            self.event(event="first_pose", camera=c, pose=list(p))
        cams = list(first_poses)
        p0 = first_poses[cams[0]]
        self.log("[preflight] to %s's first pose (outer %.3f°, inner %.3f°), then %.0f s still"
                 % (cams[0], math.degrees(p0[0]), math.degrees(p0[1]), o.hold_s))
        settled = self.try_move("pose", p0) is not None
        self.wait(o.quiet_s)
        self.hold(o.hold_s)
        step = math.radians(o.step_deg)
        for axis, name in ((0, "outer"), (1, "inner")):
            if not settled:
                self.log("[preflight] the %s steps left out: the turntable did not settle at the first pose" % name)
                continue
            targets = step_targets(p0, axis, step, within_limits, o.steps_per_axis)
            if not targets:
                self.log("[preflight] no %s step of %g° stays inside the soft limits: left out" % (name, o.step_deg))
            for target, note in targets:
                self.log("[preflight] %s %+g° and back%s" % (name, math.degrees(target[axis] - p0[axis]),
                                                            " (%s)" % note if note else ""))
                ok = self.try_move("step", target, p0, name) is not None
                self.wait(o.trace_s)
                ok = self.try_move("step", p0, target, name) is not None and ok
                self.wait(o.trace_s)
                if not ok:
                    break
        for c in cams:
            p = first_poses[c]
            if p != p0:
                if self.try_move("pose", p, p0) is None:
                    self.log("[preflight] %s: no exposures, its first pose was not reached" % c)
                    continue
                self.wait(o.quiet_s)
                p0 = p
            self.log("[preflight] %s: %d exposures at its first pose" % (c, o.captures))
            self.captures(c, p)
        self.event(event="end")
