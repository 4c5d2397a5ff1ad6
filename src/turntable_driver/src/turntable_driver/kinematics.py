"""Ideal turntable kinematics of DESIGN.md §2 (ROS-free): T_B_P = RotY(outer) · RotX(inner)."""
import math


def platform_quaternion(outer, inner):
    """Rotation of turntable_platform in turntable_base as a quaternion (x, y, z, w):
    the product q_Y(outer) * q_X(inner)."""
    cb, sb = math.cos(0.5 * outer), math.sin(0.5 * outer)
    ca, sa = math.cos(0.5 * inner), math.sin(0.5 * inner)
    return (cb * sa, sb * ca, -sb * sa, cb * ca)


def platform_rotation(outer, inner):
    """The 3x3 rotation matrix RotY(outer) · RotX(inner) as nested lists."""
    cb, sb = math.cos(outer), math.sin(outer)
    ca, sa = math.cos(inner), math.sin(inner)
    return [[cb, sb * sa, sb * ca],
            [0.0, ca, -sa],
            [-sb, cb * sa, cb * ca]]
