"""Backend ``trajectory``: a turntable already driven from ROS by ros_control (ROS-free).

The turntable's own driver runs a joint_trajectory_controller: it listens to a
``trajectory_msgs/JointTrajectory`` command topic and its hardware interface publishes the
measured joints on a ``sensor_msgs/JointState`` topic. This backend commands and reads that
controller through a *link* the node implements with rospy (so this module stays ROS-free):

    link.publish_trajectory(joint_names, points)   points: [(time_from_start s, positions, velocities)];
                                                   an empty list means "stop": the topic interface of
                                                   joint_trajectory_controller holds the current position
    link.latest_state()                            the newest JointState seen, as a StateSample or None

Joint names are mapped in the config (``trajectory.outer_joint``, ``trajectory.inner_joint``:
the controller's names of the joints that are turntable_outer and turntable_inner).

Motion: a move is sent as one trajectory sampled from the same trapezoidal profile the other
backends use (profile.py; the move's speed, by default the configured max velocity, and the
configured acceleration), one point every ``trajectory.point_period_s`` with positions and
velocities, so the controller's spline never commands more than that speed: a sweep's move at
constant speed is timed from its speed. ``motion_done`` is true once the controller's state
stamp has passed the trajectory's end; settling (tolerance held for the dwell, the settle
timeout) is then judged by the node's MoveSupervisor from the controller's measured positions,
exactly as for the serial backends.

Faults: no JointState for ``trajectory.state_timeout_s`` (on the backend clock) is a lost
connection; a JointState without one of the mapped joints, or with a non-finite position, is a
controller error that names the joint and what was received.
"""
import math
from collections import namedtuple

from .backend import Backend, BackendError, ConnectionLost, Sample
from .profile import Profile

StateSample = namedtuple("StateSample", [
    "stamp",     # s, the JointState header stamp (the controller's encoder sample)
    "arrival",   # s, backend clock time at which it was received
    "names", "positions", "velocities",
])


class TrajectoryBackend(Backend):
    kind = "trajectory"

    def __init__(self, limits, clock, traj_cfg, link):
        Backend.__init__(self, limits, clock)
        self.cfg = traj_cfg
        self.link = link
        self.joints = (traj_cfg["outer_joint"], traj_cfg["inner_joint"])
        self._connected = False
        self.motion_end = None      # controller-clock stamp at which the last trajectory ends
        self.last_stamp = None
        self.trajectories_sent = 0

    # -- connection -------------------------------------------------------------------------
    @property
    def connected(self):
        return self._connected

    def connect(self):
        self._connected = False
        try:
            state = self._fresh_state()
        except ConnectionLost:   # the same words on every attempt, so the node logs it once
            raise ConnectionLost("no current sensor_msgs/JointState on %s (is the turntable's ros_control "
                                 "driver running and publishing?)" % self.cfg["state_topic"])
        self._extract(state)        # the mapped joints are there and finite
        self.link.publish_trajectory(list(self.joints), [])   # whatever it was doing: hold
        self.motion_end = None
        self._connected = True

    def close(self):
        self._connected = False

    def hardware_id(self):
        return "ros_control joint_trajectory_controller (%s -> %s; joints %s, %s)" % (
            self.cfg["command_topic"], self.cfg["state_topic"], self.joints[0], self.joints[1])

    def status(self):
        return {"command topic": self.cfg["command_topic"], "state topic": self.cfg["state_topic"],
                "joints (outer, inner)": "%s, %s" % self.joints,
                "trajectories sent": str(self.trajectories_sent)}

    def _fresh_state(self):
        state = self.link.latest_state()
        now = self.clock()
        if state is None:
            raise ConnectionLost("no sensor_msgs/JointState received on %s (is the turntable's ros_control "
                                 "driver running?)" % self.cfg["state_topic"])
        age = now - state.arrival
        if age > self.cfg["state_timeout_s"]:
            raise ConnectionLost("no sensor_msgs/JointState on %s for %.2f s (limit trajectory.state_timeout_s "
                                 "= %.2f s): the turntable's controller stopped publishing"
                                 % (self.cfg["state_topic"], age, self.cfg["state_timeout_s"]))
        return state

    def _extract(self, state):
        out = []
        for joint in self.joints:
            if joint not in state.names:
                raise BackendError("the JointState on %s has no joint '%s' (it has: %s); check "
                                   "trajectory.outer_joint / trajectory.inner_joint"
                                   % (self.cfg["state_topic"], joint, ", ".join(state.names) or "none"))
            i = state.names.index(joint)
            if i >= len(state.positions) or not math.isfinite(state.positions[i]):
                raise BackendError("the JointState on %s gives joint '%s' no finite position (%r)"
                                   % (self.cfg["state_topic"], joint,
                                      state.positions[i] if i < len(state.positions) else "missing"))
            v = state.velocities[i] if i < len(state.velocities) else 0.0
            out.append((state.positions[i], v if math.isfinite(v) else 0.0))
        return out

    def _require(self):
        if not self._connected:
            raise ConnectionLost("not connected to the turntable controller (%s)" % self.cfg["state_topic"])

    # -- motion -----------------------------------------------------------------------------
    def sample(self):
        self._require()
        try:
            state = self._fresh_state()
        except ConnectionLost:
            self._connected = False
            raise
        (po, vo), (pi, vi) = self._extract(state)
        done = self.motion_end is None or state.stamp >= self.motion_end
        self.last_stamp = state.stamp
        return Sample(state.stamp, po, pi, vo, vi, done, None, None, None, None)

    def _move(self, outer, inner, velocities):
        self._require()
        state = self._fresh_state()
        (po, vo), (pi, vi) = self._extract(state)
        profiles = [Profile(0.0, p, v, q, vmax, lim.acceleration)
                    for p, v, q, lim, vmax in zip((po, pi), (vo, vi), (outer, inner), self.limits, velocities)]
        duration = max(pr.duration for pr in profiles)
        step = self.cfg["point_period_s"]
        n = max(1, int(math.ceil(duration / step)))
        points = []
        for k in range(1, n + 1):
            t = duration * k / n
            states = [pr.state(t) for pr in profiles]
            points.append((t, [s[0] for s in states], [s[1] for s in states]))
        self.link.publish_trajectory(list(self.joints), points)
        self.trajectories_sent += 1
        # the controller starts the trajectory on receipt (header stamp 0); its states are stamped
        # on its clock, which is the turntable host's ROS clock
        self.motion_end = state.stamp + (self.clock() - state.arrival) + duration

    def stop(self):
        self._require()
        self.link.publish_trajectory(list(self.joints), [])
        last = self.last_stamp if self.last_stamp is not None else self.clock()
        self.motion_end = last
