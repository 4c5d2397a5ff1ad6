#!/usr/bin/env python3
"""Small fake turntable + cameras for the sequencer's node tests (test/test_sequencer.py).

  /turntable/move         MoveTurntable action: "moves" for --move-time s, succeeds at the goal
  /turntable/joint_states 50 Hz
  /<cam>/capture          publishes a tiny /<cam>/image_raw + /<cam>/camera_info, then answers;
                          --hang CAM: never answers; --fail-first N: the first N calls fail
  --stream CAM            free-running camera: publishes frames at 20 Hz, no capture service
  --clock                 publishes /clock (sim time from 1000 s, 1x) for use_sim_time tests
  --no-turntable          cameras only (the real driver serves the action)
  --tag-log FILE          appends "<cam> <tag> <stamp_ns>" per answered capture
"""
import argparse
import threading
import time

import actionlib
import rospy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from turntable_calibration_msgs.msg import MoveTurntableAction, MoveTurntableResult
from turntable_calibration_msgs.srv import Capture, CaptureResponse


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cameras", default="cam0,cam1")
    ap.add_argument("--move-time", type=float, default=0.05)
    ap.add_argument("--hang", default="")
    ap.add_argument("--fail-first", type=int, default=0)
    ap.add_argument("--stream", default="")
    ap.add_argument("--clock", action="store_true")
    ap.add_argument("--tag-log", default="")
    ap.add_argument("--no-turntable", action="store_true", help="cameras only (with the real driver)")
    args = ap.parse_args(rospy.myargv()[1:])

    rospy.init_node("sequencer_fakes")
    if args.clock:
        pub_clock = rospy.Publisher("/clock", Clock, queue_size=10)

        def clock_loop():
            t0 = time.time()
            while not rospy.is_shutdown():
                pub_clock.publish(Clock(clock=rospy.Time.from_sec(1000.0 + time.time() - t0)))
                time.sleep(0.005)
        threading.Thread(target=clock_loop, daemon=True).start()
    if args.clock:
        while rospy.Time.now().is_zero() and not rospy.is_shutdown():
            time.sleep(0.01)
    state = {"outer": 0.0, "inner": 0.0}
    lock = threading.Lock()
    pub_js = rospy.Publisher("/turntable/joint_states", JointState, queue_size=10)

    def on_goal(goal):
        time.sleep(args.move_time)
        with lock:
            state["outer"], state["inner"] = goal.outer, goal.inner
        server.set_succeeded(MoveTurntableResult(success=True, message="settled", outer=goal.outer,
                                                 inner=goal.inner, stamp=rospy.Time.now(), settle_time=0.01))

    if not args.no_turntable:
        server = actionlib.SimpleActionServer("/turntable/move", MoveTurntableAction, on_goal, auto_start=False)
        server.start()

    calls = {"n": 0}
    hang = set(c for c in args.hang.split(",") if c)
    stream = set(c for c in args.stream.split(",") if c)
    pubs, seqs, services = {}, {}, []

    def frame(cam):
        seqs[cam] += 1
        img = Image(height=6, width=8, encoding="mono8", step=8, data=bytes(48))
        img.header.stamp = rospy.Time.now()
        img.header.seq = seqs[cam]
        img.header.frame_id = cam
        info = CameraInfo(height=6, width=8)
        info.header = img.header
        pubs[cam][0].publish(img)
        pubs[cam][1].publish(info)
        return img.header.stamp, seqs[cam]

    def make_handler(cam):
        def handler(req):
            if cam in hang:
                while not rospy.is_shutdown():
                    time.sleep(0.1)
            calls["n"] += 1
            if calls["n"] <= args.fail_first:
                return CaptureResponse(success=False, message="fake failure %d" % calls["n"])
            stamp, seq = frame(cam)
            if args.tag_log:
                with open(args.tag_log, "a") as f:
                    f.write("%s %s %d\n" % (cam, req.tag, stamp.to_nsec()))
            return CaptureResponse(success=True, message="", stamp=stamp, seq=seq)
        return handler

    for cam in (c for c in args.cameras.split(",") if c):
        pubs[cam] = (rospy.Publisher("/%s/image_raw" % cam, Image, queue_size=10),
                     rospy.Publisher("/%s/camera_info" % cam, CameraInfo, queue_size=10))
        seqs[cam] = 0
        if cam not in stream:
            services.append(rospy.Service("/%s/capture" % cam, Capture, make_handler(cam)))

    period = 0.02
    k = 0
    while not rospy.is_shutdown():
        with lock:
            js = JointState(name=["turntable_outer", "turntable_inner"], position=[state["outer"], state["inner"]])
        js.header.stamp = rospy.Time.now()
        if not args.no_turntable:
            pub_js.publish(js)
        if k % 2 == 0:
            for cam in stream:
                frame(cam)
        k += 1
        time.sleep(period)


if __name__ == "__main__":
    main()
