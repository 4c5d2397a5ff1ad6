"""Ideal turntable kinematics of DESIGN.md §2 for the driver's tf: T_B_P = RotY(outer) · RotX(inner),
the core's platformPose through the binding turntable_calibration_py (ROS-free)."""
import turntable_calibration_py as tcp


def platform_quaternion(outer, inner):
    """Rotation of turntable_platform in turntable_base as a quaternion (x, y, z, w), w >= 0: the
    product q_Y(outer) * q_X(inner)."""
    return tuple(float(v) for v in tcp.quaternionFromRotation(tcp.platformPose(outer, inner)[:3, :3]))


def platform_rotation(outer, inner):
    """The 3x3 rotation matrix RotY(outer) · RotX(inner) as nested lists."""
    return tcp.platformPose(outer, inner)[:3, :3].tolist()
