#!/usr/bin/python3
"""How fast one sim camera node renders in the live sim (issue 32): prints figures, asserts nothing.

    source install/setup.bash
    bench/live_sim_camera_rate.py [--size 1280x960] [--exposure-ms 2] [--line-delay-us 0] [--rate 30]
        [--speed-deg 2] [--seconds 20]

A roscore of its own, the sim turntable driver (config/turntable.yaml, backend sim) and one sim
camera node (rig_camera, backend sim) free-running at --rate Hz (its ~rate) on the default sim world
with every camera cut to --size about its principal point, exposed for --exposure-ms with a rolling
shutter of --line-delay-us a row. The turntable first rests (--seconds / 4), then sweeps the outer axis
back and forth over +-5 deg (MoveTurntable goals with outer_velocity = --speed-deg) for --seconds.
Printed: the frames per second the node delivered at rest and while moving (against the rate asked),
the node's CPU seconds per frame (/proc: the render's cost, whatever else shares the machine), the
joint states' rate and stamp spacing on /turntable/joint_states and /sim/turntable/true_joint_states,
and the encoder noise seen at rest (1-sigma of the reported angle about its mean, arcsec). The
machine's load average is printed: the machine is shared, and delivered rates scale with it.
"""
import argparse
import math
import os
import sys
import tempfile
import threading
import time

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
WORLD = os.path.join(ROOT, "config", "sim_world.yaml")
TURNTABLE = os.path.join(ROOT, "config", "turntable.yaml")
ARCSEC = math.pi / (180.0 * 3600.0)


def cut_world(path, width, height, exposure_s, line_delay_us):
    w = yaml.safe_load(open(WORLD))
    for c in w["cameras"]:
        c["cx"] -= (c["width"] - width) / 2.0
        c["cy"] -= (c["height"] - height) / 2.0
        c["width"], c["height"] = width, height
        c["image"]["exposure_s"] = exposure_s
        c["image"]["rolling_shutter_line_delay_us"] = line_delay_us
    yaml.safe_dump(w, open(path, "w"))
    return path


def cpu_seconds(pid):
    """utime + stime of a process and its waited-for children (s)."""
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return sum(int(x) for x in fields[11:15]) / os.sysconf("SC_CLK_TCK")


class Recorder:
    def __init__(self, rospy, topic, msg_type, keep):
        self.lock = threading.Lock()
        self.rows = []
        self.keep = keep
        self.sub = rospy.Subscriber(topic, msg_type, self._cb, queue_size=50, tcp_nodelay=True)

    def _cb(self, msg):
        row = (time.monotonic(), msg.header.stamp.to_sec()) + tuple(self.keep(msg))
        with self.lock:
            self.rows.append(row)

    def between(self, t0, t1):
        with self.lock:
            return [r for r in self.rows if t0 <= r[0] < t1]


def spacing(rows):
    if len(rows) < 2:
        return float("nan"), float("nan")
    d = [b[1] - a[1] for a, b in zip(rows, rows[1:])]
    return sum(d) / len(d), max(d)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", default="1280x960")
    ap.add_argument("--exposure-ms", type=float, default=2.0)
    ap.add_argument("--line-delay-us", type=float, default=0.0)
    ap.add_argument("--rate", type=float, default=30.0, help="the camera node's ~rate, Hz")
    ap.add_argument("--speed-deg", type=float, default=2.0, help="the sweep's outer_velocity, deg/s")
    ap.add_argument("--seconds", type=float, default=20.0, help="seconds of sweeping")
    args = ap.parse_args(argv)
    width, height = (int(x) for x in args.size.split("x"))
    from rig_bringup.processes import RosMaster
    work = tempfile.mkdtemp(prefix="live_sim_camera_rate_")
    world = cut_world(os.path.join(work, "world.yaml"), width, height, args.exposure_ms * 1e-3, args.line_delay_us)
    print("%d cores; load average %s; sim camera %dx%d, exposure %.3f ms, line delay %.2f us, ~rate %.1f Hz; sweep "
          "at %.2f deg/s" % (os.cpu_count(), " ".join("%.2f" % x for x in os.getloadavg()), width, height,
                             args.exposure_ms, args.line_delay_us, args.rate, args.speed_deg))
    master = RosMaster(log_dir=work)
    os.environ.update({k: v for k, v in master.env.items() if k.startswith("ROS_")})
    try:
        driver = master.rosrun("turntable_driver", "turntable_driver", "turntable_driver_node", "_config:=" + TURNTABLE,
                               "_backend:=sim", "_sim_world:=" + world)
        cam = master.rosrun("camera_cam0", "rig_camera", "camera_node", "_camera_name:=cam0", "_backend:=sim",
                            "_sim_world:=" + world, "_rate:=%g" % args.rate,
                            "_camera_info_url:=file://" + os.path.join(work, "cam0_info.yaml"))
        import actionlib
        import rospy
        from sensor_msgs.msg import Image, JointState
        from turntable_calibration_msgs.msg import MoveTurntableAction, MoveTurntableGoal
        rospy.init_node("live_sim_camera_rate", anonymous=True, disable_signals=True)
        images = Recorder(rospy, "/cam0/image_raw", Image, lambda m: ())
        js = Recorder(rospy, "/turntable/joint_states", JointState, lambda m: (m.position[0], m.velocity[0]))
        true_js = Recorder(rospy, "/sim/turntable/true_joint_states", JointState, lambda m: (m.position[0],))
        client = actionlib.SimpleActionClient("/turntable/move", MoveTurntableAction)
        if not client.wait_for_server(rospy.Duration(60)):
            raise RuntimeError("no /turntable/move:\n" + driver.output()[-2000:])
        deadline = time.monotonic() + 60
        while not images.between(0, float("inf")):
            if time.monotonic() > deadline or not cam.alive():
                raise RuntimeError("no image from the camera node:\n" + cam.output()[-2000:])
            time.sleep(0.2)
        pid = cam.proc.pid

        def phase(seconds, moving):
            t0, c0 = time.monotonic(), cpu_seconds(pid)
            target = math.radians(5.0)
            while time.monotonic() - t0 < seconds:
                if not moving:
                    time.sleep(0.1)
                    continue
                goal = MoveTurntableGoal(outer=target, inner=0.0, outer_velocity=math.radians(args.speed_deg))
                client.send_goal(goal)
                client.wait_for_result(rospy.Duration(max(1.0, seconds - (time.monotonic() - t0))))
                if client.get_result() is None:
                    client.cancel_goal()
                target = -target
            t1 = time.monotonic()
            return t0, t1, cpu_seconds(pid) - c0

        client.send_goal_and_wait(MoveTurntableGoal(outer=math.radians(-5.0), inner=0.0))
        rest = phase(args.seconds / 4.0, False)
        move = phase(args.seconds, True)
        for name, (t0, t1, cpu) in (("at rest", rest), ("sweeping", move)):
            n = len(images.between(t0, t1))
            frames_s = n / (t1 - t0)
            print("%-9s %5.1f s: %4d frames, %5.2f frames/s delivered of %.1f asked; camera node CPU %.3f s a frame "
                  "(%.1f frames/s a core)" % (name, t1 - t0, n, frames_s, args.rate, cpu / max(n, 1),
                                              n / cpu if cpu > 0 else float("nan")))
        t0, t1, _ = move
        for topic, rec in (("/turntable/joint_states", js), ("/sim/turntable/true_joint_states", true_js)):
            rows = rec.between(t0, t1)
            mean, worst = spacing(rows)
            print("%-34s %6.1f Hz (stamps every %.2f ms on average, at most %.2f ms apart)" % (
                topic, len(rows) / (t1 - t0), mean * 1e3, worst * 1e3))
        vel = [r[3] for r in js.between(t0, t1)]
        if vel:
            print("outer velocity while sweeping: at most %.3f deg/s" % math.degrees(max(abs(v) for v in vel)))
        t0, t1, _ = rest
        at_rest = [r[2] for r in js.between(t0, t1)]
        if len(at_rest) > 2:
            m = sum(at_rest) / len(at_rest)
            sd = math.sqrt(sum((x - m) ** 2 for x in at_rest) / (len(at_rest) - 1))
            print("encoder noise at rest: %.3f arcsec 1-sigma over %d joint states" % (sd / ARCSEC, len(at_rest)))
        print("load average %s" % " ".join("%.2f" % x for x in os.getloadavg()))
    finally:
        master.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
