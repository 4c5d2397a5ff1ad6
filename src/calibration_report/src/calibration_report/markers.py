"""rig_markers: the rig as rviz markers, from a calibration result.

    rosrun calibration_report rig_markers _calibration:=/path/to/result[/calibration.yaml]

Publishes (latched) `~topic` (visualization_msgs/MarkerArray, default /calibration/rig_markers):
  - ns `frusta`: each camera's field of view as a pyramid of lines in its own optical frame (the
    frame is the camera's name, e.g. `cam0`), built from its intrinsics and distortion;
  - ns `camera_labels`: the camera names above the apexes;
  - ns `board`: every board placement as a checkerboard (triangles) with its outline in
    `~board_frame` (turntable_base), at T_base_board.
Reloads calibration.yaml whenever it changes (checked every 1/`~rate` s); a file that disappears or
is malformed keeps the last good markers and logs why.
With `~publish_tf` it also broadcasts /tf_static `turntable_platform` -> camN from the file (for
looking at a result without the calibration node), and with `~turntable_pose_deg: [outer, inner]`
also `turntable_base` -> `turntable_platform` at those angles (for looking at it without the
turntable driver: never beside a running driver). The transforms are published by the one
publisher of a result file, `rosrun turntable_calibration calibration_tf_publisher`, started here
as a child process (node `<this node>_tf`, same folder, prefix, angles and rate).
"""
import math
import os
import time

import numpy as np
import turntable_calibration_py as tcp
from turntable_calibration_files.results import ResultFolder, ResultFolderError

from . import geometry

# rviz colours (r, g, b) of the cameras; the report's palette.
CAMERA_RGB = [(0.12, 0.47, 0.71), (0.17, 0.63, 0.17), (0.58, 0.40, 0.74), (1.0, 0.50, 0.05),
              (0.55, 0.34, 0.29), (0.09, 0.75, 0.81), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5)]


def camera_rgb(i):
    return CAMERA_RGB[i % len(CAMERA_RGB)]


def frustum_segments(camera, depth, per_edge=6):
    """Line segments (2N x 3, pairs) of a camera's frustum in its optical frame: the four edges from
    the apex to the image corners and the (curved) image border at z = depth."""
    apex, outline, corners = geometry.frustum(camera, depth, per_edge)
    seg = []
    for c in corners:
        seg += [apex, c]
    for a, b in zip(outline[:-1], outline[1:]):
        seg += [a, b]
    return np.array(seg)


def build_markers(result, stamp, frustum_depth=0.15, board_frame="turntable_base", frame_prefix=""):
    """visualization_msgs/MarkerArray for a ResultFolder (rospy messages; stamp a rospy.Time)."""
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    arr = MarkerArray()
    for i, cam in enumerate(result.cameras):
        r, g, b = camera_rgb(i)
        m = Marker()
        m.header.frame_id = frame_prefix + cam.name
        m.header.stamp = stamp
        m.ns, m.id, m.type, m.action = "frusta", i, Marker.LINE_LIST, Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = 0.004
        m.color = ColorRGBA(r, g, b, 1.0)
        m.points = [Point(*p) for p in frustum_segments(cam, frustum_depth)]
        m.frame_locked = True
        arr.markers.append(m)
        t = Marker()
        t.header = m.header
        t.ns, t.id, t.type, t.action = "camera_labels", i, Marker.TEXT_VIEW_FACING, Marker.ADD
        t.pose.position.y = -0.02  # optical y is down: above the apex
        t.pose.orientation.w = 1.0
        t.scale.z = 0.03
        t.color = ColorRGBA(r, g, b, 1.0)
        t.text = cam.name
        t.frame_locked = True
        arr.markers.append(t)
    for j, board in enumerate(result.boards):
        qx, qy, qz, qw = (float(v) for v in tcp.quaternionFromRotation(board.T_base_board[:3, :3]))
        tx, ty, tz = board.T_base_board[:3, 3]
        m = Marker()
        m.header.frame_id = board_frame
        m.header.stamp = stamp
        m.ns, m.id, m.type, m.action = "board", 2 * j, Marker.TRIANGLE_LIST, Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = tx, ty, tz
        m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = qx, qy, qz, qw
        m.scale.x = m.scale.y = m.scale.z = 1.0
        m.color = ColorRGBA(1.0, 1.0, 1.0, 1.0)
        s = board.square_size
        black, white = ColorRGBA(0.05, 0.05, 0.05, 1.0), ColorRGBA(0.95, 0.95, 0.95, 1.0)
        # Squares from corner (-1, -1) to (cols, rows): the square whose top-left inner corner is (r, c).
        for rr in range(-1, board.rows):
            for cc in range(-1, board.cols):
                x0, y0, x1, y1 = cc * s, rr * s, (cc + 1) * s, (rr + 1) * s
                col = black if (rr + cc) % 2 == 0 else white
                for p in ((x0, y0), (x1, y0), (x1, y1), (x0, y0), (x1, y1), (x0, y1)):
                    m.points.append(Point(p[0], p[1], 0.0))
                    m.colors.append(col)
        arr.markers.append(m)
        o = Marker()
        o.header = m.header
        o.ns, o.id, o.type, o.action = "board", 2 * j + 1, Marker.LINE_STRIP, Marker.ADD
        o.pose = m.pose
        o.scale.x = 0.006
        o.color = ColorRGBA(0.9, 0.1, 0.1, 1.0)
        o.points = [Point(*p) for p in board.outline()]
        arr.markers.append(o)
    return arr


def with_deletions(arr, previous):
    """Adds DELETE markers for the (ns, id, frame) of `previous` that `arr` no longer holds; returns
    the keys of `arr`. (Not DELETEALL: with a DELETEALL first in the array, rviz 1.14 was seen to
    draw the board, in the fixed frame, but none of the markers in the camera frames.)"""
    from visualization_msgs.msg import Marker
    keys = {(m.ns, m.id): m.header.frame_id for m in arr.markers}
    for (ns, mid), frame in previous.items():
        if (ns, mid) not in keys:
            d = Marker()
            d.header.frame_id = frame
            d.ns, d.id, d.action = ns, mid, Marker.DELETE
            arr.markers.append(d)
    return keys


def tf_publisher_command(node_name, calibration_yaml, frame_prefix="", turntable_angles_deg=None,
                         base_frame="turntable_base", rate=1.0):
    """The calibration_tf_publisher command that publishes what ~publish_tf asks for."""
    cmd = ["rosrun", "turntable_calibration", "calibration_tf_publisher", "__name:=%s_tf" % node_name,
           "_calibration_file:=%s" % calibration_yaml, "_use_file_frame:=true", "_frame_prefix:=%s" % frame_prefix,
           "_base_frame:=%s" % base_frame, "_rate:=%r" % float(rate)]
    if turntable_angles_deg is not None:
        cmd.append("_turntable_pose_deg:=[%r, %r]" % tuple(float(a) for a in turntable_angles_deg))
    return cmd


def _die_with_parent(sig):
    """In a child process: receive `sig` when the parent dies (Linux prctl PR_SET_PDEATHSIG)."""
    import ctypes
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(sig))
    except OSError:
        pass


def resolve_folder(path):
    """A result folder from a folder or a calibration.yaml path."""
    path = os.path.abspath(os.path.expanduser(path))
    return os.path.dirname(path) if path.endswith(".yaml") else path


def main():
    import rospy
    from visualization_msgs.msg import MarkerArray

    rospy.init_node("rig_markers")

    def fail(message):
        rospy.logfatal(message)
        rospy.signal_shutdown(message)  # rospy's threads would keep the process alive otherwise
        raise SystemExit(2)
    path = rospy.get_param("~calibration", "")
    if not path:
        fail("parameter ~calibration (%s) is required: a result folder or its calibration.yaml"
             % rospy.resolve_name("~calibration"))
    folder = resolve_folder(path)
    depth = float(rospy.get_param("~frustum_depth", 0.15))
    rate = float(rospy.get_param("~rate", 1.0))
    board_frame = str(rospy.get_param("~board_frame", "turntable_base"))
    prefix = str(rospy.get_param("~frame_prefix", ""))
    publish_tf = bool(rospy.get_param("~publish_tf", False))
    angles = rospy.get_param("~turntable_pose_deg", [])
    try:
        angles = [math.radians(float(a)) for a in angles] if angles else None
    except (TypeError, ValueError):
        angles = "bad"
    if angles == "bad" or (angles is not None and len(angles) != 2):
        fail("parameter ~turntable_pose_deg must be [outer, inner] in degrees (got %r)"
             % rospy.get_param("~turntable_pose_deg"))
    if angles is not None and not publish_tf:
        fail("parameter ~turntable_pose_deg needs ~publish_tf: true")
    if not depth > 0 or not rate > 0:
        fail("parameters ~frustum_depth and ~rate must be positive (got %g, %g)" % (depth, rate))
    topic = str(rospy.get_param("~topic", "/calibration/rig_markers"))
    pub = rospy.Publisher(topic, MarkerArray, queue_size=1, latch=True)
    calib = os.path.join(folder, "calibration.yaml")
    state = {"mtime": None, "problem": None, "published": {}, "tf": None}

    tf_seen = {"frames": set()}

    def wait_for_frames(frames, timeout):
        """Until every frame is on /tf_static (from the publisher started here) or the timeout."""
        from tf2_msgs.msg import TFMessage
        if state.get("tf_sub") is None:
            def seen(msg):
                if msg._connection_header.get("callerid", "").endswith(rospy.get_name() + "_tf"):
                    tf_seen["frames"] = {t.child_frame_id for t in msg.transforms}
            state["tf_sub"] = rospy.Subscriber("/tf_static", TFMessage, seen)
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            if set(frames) <= tf_seen["frames"]:
                return True
            time.sleep(0.05)
        return False

    def start_tf_publisher():
        # The one /tf_static publisher of a result file (it reloads the file itself).
        import signal
        import subprocess
        node = rospy.get_name().rsplit("/", 1)[-1]
        deg = [math.degrees(a) for a in angles] if angles is not None else None
        cmd = tf_publisher_command(node, calib, prefix, deg, board_frame, rate)
        state["tf"] = subprocess.Popen(cmd, preexec_fn=lambda: _die_with_parent(signal.SIGTERM))
        rospy.on_shutdown(lambda: state["tf"].poll() is None and state["tf"].terminate())

    def check(_event=None):
        try:
            st = os.stat(calib)
            key = (st.st_mtime_ns, st.st_size, st.st_ino)
        except OSError:
            key = None
        if key == state["mtime"]:
            return
        try:
            result = ResultFolder(folder)
        except (ResultFolderError, OSError, ValueError, TypeError) as e:
            msg = str(e)
            if msg != state["problem"]:
                rospy.logwarn("rig_markers: %s (keeping the last markers)" % msg)
                state["problem"] = msg
            state["mtime"] = key
            return
        state["mtime"], state["problem"] = key, None
        # Stamp 0: rviz draws the markers at the latest transform of their frame, so the frusta
        # follow the turntable (a real stamp would be looked up once, before the motion).
        arr = build_markers(result, rospy.Time(0), depth, board_frame, prefix)
        state["published"] = with_deletions(arr, state["published"])
        if publish_tf:
            # rviz drops markers whose frame it cannot transform yet: the camera frames go out first.
            frames = [prefix + c.name for c in result.cameras]
            if state["tf"] is None:
                start_tf_publisher()
            if not wait_for_frames(frames, 15.0):
                rospy.logwarn("rig_markers: calibration_tf_publisher has not published %s yet" % ", ".join(frames))
        pub.publish(arr)
        if publish_tf:
            # Once more when every subscriber (rviz) surely has the new transforms too: a marker
            # that reached rviz before its frame is dropped, not drawn later.
            rospy.Timer(rospy.Duration(1.0), lambda _e: pub.publish(arr), oneshot=True)
        rospy.loginfo("rig_markers: %d camera frusta and %d board(s) from %s"
                      % (len(result.cameras), len(result.boards), calib))

    check()
    rospy.Timer(rospy.Duration(1.0 / rate), check)
    rospy.spin()
