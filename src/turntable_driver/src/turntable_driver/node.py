"""The turntable driver node: a thin ROS wrapper over the ROS-free backends and supervisor.

Graph (names are the contract of DESIGN.md §3):
    publishes  /turntable/joint_states            sensor_msgs/JointState (measured, rad, rad/s)
               /sim/turntable/true_joint_states   sensor_msgs/JointState (sim backend: truth)
               tf turntable_base -> turntable_platform  (measured: RotY(outer) · RotX(inner))
               /diagnostics                       diagnostic_msgs/DiagnosticArray
    action     /turntable/move                    turntable_calibration_msgs/MoveTurntable
                                                  (goal outer/inner rad; outer_velocity/inner_velocity
                                                  rad/s, this move's speed per axis, 0 = max_velocity)
"""
import math
import threading
import time

import actionlib
import diagnostic_updater
import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import JointState
from turntable_calibration_msgs.msg import MoveTurntableAction, MoveTurntableFeedback, MoveTurntableResult

from . import config
from .backend import BackendError, ConnectionLost, GoalRejected, check_target, check_velocities
from .esp301 import Esp301Backend
from .kinematics import platform_quaternion
from .pi_gcs import PiGcsBackend
from .settle import ARCSEC, MoveSupervisor, standstill_criterion
from .sim_backend import SimBackend
from .trajectory_backend import StateSample, TrajectoryBackend

JOINT_NAMES = ("turntable_outer", "turntable_inner")
BASE_FRAME = "turntable_base"
PLATFORM_FRAME = "turntable_platform"
JOINT_STATES_TOPIC = "/turntable/joint_states"
TRUE_JOINT_STATES_TOPIC = "/sim/turntable/true_joint_states"
MOVE_ACTION = "/turntable/move"


def read_parameters():
    """Private parameters -> (validated config, sim world or None). Fails loudly naming the key."""
    path = rospy.get_param("~config", None)
    if not path:
        raise config.ConfigError("ROS parameter ~config is required: the path of the driver config "
                                 "YAML (e.g. config/turntable.yaml)")
    overrides = {}
    for param, key in (("~backend", "backend"), ("~port", "port"), ("~rate_hz", "rate_hz")):
        if rospy.has_param(param):
            value = rospy.get_param(param)
            overrides[key] = str(value) if key in ("backend", "port") else value
    cfg = config.load(str(path), overrides)
    world = None
    if cfg["backend"] == "sim":
        world_path = rospy.get_param("~sim_world", None)
        if not world_path:
            raise config.ConfigError("ROS parameter ~sim_world is required with backend sim: the path of "
                                     "the sim world YAML (e.g. config/sim_world.yaml)")
        world = config.load_sim_world(str(world_path))
    return cfg, world


def ros_clock():
    return rospy.Time.now().to_sec()


class RosTrajectoryLink:
    """The trajectory backend's link to a ros_control joint_trajectory_controller: a
    trajectory_msgs/JointTrajectory publisher and a sensor_msgs/JointState subscriber."""

    def __init__(self, cfg):
        from trajectory_msgs.msg import JointTrajectory
        self._type = JointTrajectory
        self._lock = threading.Lock()
        self._latest = None
        self.pub = rospy.Publisher(cfg["command_topic"], JointTrajectory, queue_size=5)
        self.sub = rospy.Subscriber(cfg["state_topic"], JointState, self._on_state, queue_size=50)

    def _on_state(self, msg):
        s = StateSample(msg.header.stamp.to_sec(), ros_clock(), list(msg.name), list(msg.position),
                        list(msg.velocity))
        with self._lock:
            self._latest = s

    def latest_state(self):
        with self._lock:
            return self._latest

    def publish_trajectory(self, joint_names, points):
        from trajectory_msgs.msg import JointTrajectoryPoint
        msg = self._type()
        msg.header.stamp = rospy.Time(0)   # start on receipt
        msg.joint_names = list(joint_names)
        for t, pos, vel in points:
            msg.points.append(JointTrajectoryPoint(positions=list(pos), velocities=list(vel),
                                                   time_from_start=rospy.Duration.from_sec(t)))
        self.pub.publish(msg)


class TurntableDriverNode:
    def __init__(self, cfg, world):
        self.cfg = cfg
        self.limits = config.axis_limits(cfg)
        if cfg["backend"] == "sim":
            self.backend = SimBackend(self.limits, ros_clock, world, cfg["sim"])
        elif cfg["backend"] == "trajectory":
            self.backend = TrajectoryBackend(self.limits, ros_clock, cfg["trajectory"],
                                             RosTrajectoryLink(cfg["trajectory"]))
        elif cfg["backend"] == "pi_gcs":
            self.backend = PiGcsBackend(self.limits, ros_clock, cfg["pi_gcs"])
        else:
            self.backend = Esp301Backend(self.limits, ros_clock, cfg["serial"])
        settle = cfg["settle"]
        self.tolerance = settle["tolerance_arcsec"] * ARCSEC
        self.dwell = settle["dwell_s"]
        self.settle_timeout = settle["timeout_s"]
        self.standstill = standstill_criterion(settle["encoder_noise_arcsec"] * ARCSEC, settle["standstill_window_s"])

        self.backend_lock = threading.Lock()   # every backend call
        self.cond = threading.Condition()      # new samples for the action thread
        self.latest = None
        self.latest_move_id = 0
        self.seq = 0
        self.move_id = 0
        self.pending_faults = []
        self.connection_error = "not connected yet"
        self.disconnects = 0
        self.last_connect_attempt = -float("inf")
        self.motion_state = "idle"
        self.target = None
        self.last_result = "none yet"

        self.js_pub = rospy.Publisher(JOINT_STATES_TOPIC, JointState, queue_size=20)
        self.true_pub = (rospy.Publisher(TRUE_JOINT_STATES_TOPIC, JointState, queue_size=20)
                         if cfg["backend"] == "sim" else None)
        self.tf = tf2_ros.TransformBroadcaster()

        self.updater = diagnostic_updater.Updater()
        self.updater.setHardwareID(self.backend.hardware_id())
        self.updater.add("turntable connection", self._diag_connection)
        self.updater.add("turntable motion", self._diag_motion)
        rate = cfg["rate_hz"]
        self.freq = diagnostic_updater.FrequencyStatus(
            diagnostic_updater.FrequencyStatusParam({"min": rate, "max": rate}, 0.1, 5),
            "turntable joint_states rate")
        self.updater.add(self.freq)

        self.server = actionlib.SimpleActionServer(MOVE_ACTION, MoveTurntableAction,
                                                   execute_cb=self.execute, auto_start=False)
        self.server.start()
        rospy.loginfo("turntable driver up: backend %s, %.1f Hz, limits outer [%g, %g] deg, inner [%g, %g] deg",
                      cfg["backend"], rate, cfg["joints"]["outer"]["min_deg"], cfg["joints"]["outer"]["max_deg"],
                      cfg["joints"]["inner"]["min_deg"], cfg["joints"]["inner"]["max_deg"])

    # -- sampling loop ----------------------------------------------------------------------
    def spin(self):
        rate = rospy.Rate(self.cfg["rate_hz"])
        while not rospy.is_shutdown():
            self.step()
            self.updater.update()
            try:
                rate.sleep()
            except rospy.ROSTimeMovedBackwardsException:
                pass
            except rospy.ROSInterruptException:
                break
        with self.backend_lock:
            if self.backend.connected:
                try:
                    self.backend.stop()
                except BackendError:
                    pass
                self.backend.close()

    def _try_connect(self):
        now = time.monotonic()
        section = {"serial": "serial", "pi_gcs": "pi_gcs"}.get(self.cfg["backend"])
        period = self.cfg[section]["reconnect_period_s"] if section else (
            0.2 if self.cfg["backend"] == "trajectory" else 0.0)
        if now - self.last_connect_attempt < period:
            return False
        self.last_connect_attempt = now
        try:
            self.backend.connect()
        except BackendError as e:
            if str(e) != self.connection_error:
                rospy.logerr("turntable: cannot connect: %s (retrying every %.1f s)", e, period)
            self.connection_error = str(e)
            return False
        rospy.loginfo("turntable: connected to %s (axes stopped)", self.backend.hardware_id())
        self.updater.setHardwareID(self.backend.hardware_id())
        self.connection_error = ""
        return True

    def step(self):
        with self.backend_lock:
            if not self.backend.connected and not self._try_connect():
                return
            try:
                sample = self.backend.sample()
            except ConnectionLost as e:
                self._lost(str(e))
                return
            except BackendError as e:   # a garbled answer: treat the line as unreliable
                self.backend.close()
                self._lost("protocol error: %s" % e)
                return
            move_id = self.move_id
            faults = self.backend.take_faults()
        if self.latest is not None and sample.stamp <= self.latest.stamp and not faults:
            return   # no new encoder sample since the last one (a backend fed by a slower topic)
        self.publish(sample)
        with self.cond:
            self.latest = sample
            self.latest_move_id = move_id
            self.seq += 1
            self.pending_faults.extend(faults)
            self.cond.notify_all()

    def _lost(self, why):
        self.disconnects += 1
        self.connection_error = why
        rospy.logerr("turntable: connection lost: %s; motion stopped, reconnecting", why)
        self.last_connect_attempt = time.monotonic()
        with self.cond:
            self.cond.notify_all()
        self.updater.force_update()

    def publish(self, s):
        stamp = rospy.Time.from_sec(s.stamp)
        js = JointState()
        js.header.stamp = stamp
        js.name = list(JOINT_NAMES)
        js.position = [s.outer, s.inner]
        js.velocity = [s.outer_velocity, s.inner_velocity]
        self.js_pub.publish(js)
        if self.true_pub is not None and s.true_outer is not None:
            tj = JointState()
            tj.header.stamp = stamp
            tj.name = list(JOINT_NAMES)
            tj.position = [s.true_outer, s.true_inner]
            tj.velocity = [s.true_outer_velocity, s.true_inner_velocity]
            self.true_pub.publish(tj)
        t = TransformStamped()
        t.header.stamp = stamp
        t.header.frame_id = BASE_FRAME
        t.child_frame_id = PLATFORM_FRAME
        q = platform_quaternion(s.outer, s.inner)
        t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = q
        self.tf.sendTransform(t)
        self.freq.tick()

    # -- the action -------------------------------------------------------------------------
    def _stop(self):
        with self.backend_lock:
            if self.backend.connected:
                try:
                    self.backend.stop()
                except BackendError as e:
                    rospy.logerr("turntable: stop failed: %s", e)

    def _finish(self, kind, message, sample, settle_time=float("nan")):
        result = MoveTurntableResult()
        result.success = kind == "succeeded"
        result.message = message
        result.settle_time = settle_time
        if sample is not None:
            result.outer = sample.outer
            result.inner = sample.inner
            result.stamp = rospy.Time.from_sec(sample.stamp)
        self.last_result = "%s: %s" % (kind, message)
        self.motion_state = "idle"
        log = rospy.loginfo if kind == "succeeded" else rospy.logwarn
        log("turntable move %s: %s", kind, message)
        {"succeeded": self.server.set_succeeded, "aborted": self.server.set_aborted,
         "preempted": self.server.set_preempted}[kind](result, message)
        self.updater.force_update()

    def execute(self, goal):
        target = (goal.outer, goal.inner)
        with self.cond:
            latest = self.latest
        try:
            check_target(self.limits, goal.outer, goal.inner)
            velocities = check_velocities(self.limits, goal.outer_velocity, goal.inner_velocity)
        except GoalRejected as e:
            self._finish("aborted", "goal refused: %s" % e, latest)
            return
        with self.backend_lock:
            if not self.backend.connected:
                self._finish("aborted", "goal refused: not connected to the turntable controller (%s); no motion"
                             % self.connection_error, latest)
                return
            try:
                self.backend.take_faults()
                self.backend.move(goal.outer, goal.inner, goal.outer_velocity, goal.inner_velocity)
            except GoalRejected as e:
                self._finish("aborted", "goal refused: %s" % e, latest)
                return
            except ConnectionLost as e:
                self._lost(str(e))
                self._finish("aborted", "connection to the turntable controller lost while commanding the move: %s"
                             % e, latest)
                return
            except BackendError as e:
                self._finish("aborted", "the controller refused the move: %s; motion stopped" % e, latest)
                return
            self.move_id += 1
            my_move = self.move_id
        self.target = target
        self.motion_state = "moving"
        supervisor = None
        feedback = MoveTurntableFeedback()
        with self.cond:
            self.pending_faults = []
            seq = self.seq
        while True:
            with self.cond:
                self.cond.wait_for(lambda: self.seq != seq or not self.backend.connected, timeout=0.1)
                fresh = self.seq != seq and self.latest_move_id == my_move
                seq = self.seq
                sample = self.latest
                faults, self.pending_faults = self.pending_faults, []
            if rospy.is_shutdown():
                self._stop()
                self._finish("aborted", "driver shutting down; motion stopped", sample)
                return
            if self.server.is_preempt_requested():
                self._stop()
                if self.server.is_new_goal_available():
                    self._finish("preempted", "preempted by a new goal; motion stopped for the new goal", sample)
                else:
                    self._finish("preempted", "canceled; motion stopped", sample)
                return
            if not self.backend.connected:
                self._finish("aborted", "connection to the turntable controller lost during the move (%s); "
                             "the driver stops the axes when the line is back" % self.connection_error, sample)
                return
            if faults:
                self._stop()
                self._finish("aborted", "controller error during the move: %s; motion stopped"
                             % "; ".join(faults), sample)
                return
            if not fresh:
                continue
            if supervisor is None:
                supervisor = MoveSupervisor(target, sample, self.limits, self.tolerance, self.dwell,
                                            self.settle_timeout, self.standstill, velocities)
            progress = supervisor.update(sample)
            self.motion_state = progress.state
            feedback.outer, feedback.inner = sample.outer, sample.inner
            feedback.outer_velocity, feedback.inner_velocity = sample.outer_velocity, sample.inner_velocity
            feedback.state = "settling" if progress.state in ("settling", "settled") else "moving"
            self.server.publish_feedback(feedback)
            if progress.settled:
                self._finish("succeeded", progress.message, sample, progress.settle_time)
                return
            if progress.timed_out:
                self._stop()
                self._finish("aborted", progress.message, sample)
                self.motion_state = "fault: did not settle"
                return

    # -- diagnostics ------------------------------------------------------------------------
    def _diag_connection(self, stat):
        if self.backend.connected:
            stat.summary(DiagnosticStatus.OK, "connected to %s" % self.backend.hardware_id())
        else:
            stat.summary(DiagnosticStatus.ERROR, "disconnected: %s" % self.connection_error)
        stat.add("backend", self.cfg["backend"])
        stat.add("connection losses", str(self.disconnects))
        for k, v in self.backend.status().items():
            stat.add(k, v)
        return stat

    def _diag_motion(self, stat):
        state = self.motion_state
        level = DiagnosticStatus.WARN if state.startswith("fault") else DiagnosticStatus.OK
        if not self.backend.connected:
            level, state = DiagnosticStatus.ERROR, "stopped (no connection)"
        stat.summary(level, state)
        s = self.latest
        if s is not None:
            stat.add("outer (deg)", "%.6f" % math.degrees(s.outer))
            stat.add("inner (deg)", "%.6f" % math.degrees(s.inner))
            stat.add("motion done", str(s.motion_done))
        if self.target is not None:
            stat.add("target outer (deg)", "%.6f" % math.degrees(self.target[0]))
            stat.add("target inner (deg)", "%.6f" % math.degrees(self.target[1]))
        stat.add("last result", self.last_result)
        return stat


def main():
    rospy.init_node("turntable_driver")
    try:
        cfg, world = read_parameters()
    except config.ConfigError as e:
        rospy.logfatal("turntable_driver: %s", e)
        raise SystemExit(1)
    node = TurntableDriverNode(cfg, world)
    node.spin()
