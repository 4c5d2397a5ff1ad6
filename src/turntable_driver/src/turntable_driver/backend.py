"""The one interface every turntable backend implements (ROS-free).

Angles are radians and joint order is (outer, inner) everywhere in this interface: outer is the
rotation about the turntable_base Y axis, inner the rotation about the platform X axis.
Times are seconds on the clock given to the backend (the node passes ROS time, so sim time works).

Safety contract: ``move()`` refuses (raises GoalRejected, commands nothing) any target that is not
finite or lies outside the soft limits, and any per-axis speed limit of the move that is negative,
not finite or above the configured maximum; backends never command a speed above it. Subclasses
implement ``_move(outer, inner, velocities)``; the checks live here so no backend can skip them.

Speed of a move (issue 32, MoveTurntable's outer_velocity / inner_velocity): ``move(outer, inner,
outer_velocity, inner_velocity)`` in rad/s per axis, 0 (the default) = the configured max_velocity.
``_move`` receives the resolved speeds (rad/s, each in (0, max_velocity]) and moves each axis at
most that fast, with the configured acceleration; a move at the configured speeds commands exactly
what it did before speeds existed.
"""
import math
from collections import namedtuple


class TurntableError(Exception):
    """Base of every error raised by the driver library."""


class GoalRejected(TurntableError):
    """A target refused before any motion (NaN, infinite, outside the soft limits)."""


class BackendError(TurntableError):
    """The controller reported an error (the message says which and on what command)."""


class ConnectionLost(BackendError):
    """The line to the controller dropped or the controller stopped answering."""


Sample = namedtuple("Sample", [
    "stamp",          # s, clock time at which the encoders were sampled
    "outer", "inner",                    # measured angles, rad
    "outer_velocity", "inner_velocity",  # measured velocities, rad/s
    "motion_done",    # True when the commanded trajectory of both axes is complete
    "true_outer", "true_inner",                    # sim only: true mechanical angles, else None
    "true_outer_velocity", "true_inner_velocity",  # sim only, else None
])


class AxisLimits(namedtuple("AxisLimits", ["name", "min", "max", "max_velocity", "acceleration"])):
    """Soft limits (rad), max velocity (rad/s) and acceleration (rad/s^2) of one joint."""

    def check(self, value):
        if not isinstance(value, (int, float)) or math.isnan(value):
            raise GoalRejected("%s target is NaN; refused, no motion" % self.name)
        if math.isinf(value):
            raise GoalRejected("%s target is infinite; refused, no motion" % self.name)
        if value < self.min or value > self.max:
            raise GoalRejected(
                "%s target %.6f rad (%.4f deg) is outside the soft limits [%.6f, %.6f] rad "
                "([%.4f, %.4f] deg); refused, no motion"
                % (self.name, value, math.degrees(value), self.min, self.max,
                   math.degrees(self.min), math.degrees(self.max)))


def check_target(limits, outer, inner):
    """Raise GoalRejected unless (outer, inner) is finite and inside ``limits`` = (outer, inner)."""
    limits[0].check(outer)
    limits[1].check(inner)


def check_velocity(limit, value):
    """The speed (rad/s) a move of this axis may reach: ``value``, or the configured max_velocity
    for 0; raises GoalRejected for a negative, non-finite or too high value."""
    if not isinstance(value, (int, float)) or math.isnan(value):
        raise GoalRejected("%s velocity is NaN; refused, no motion" % limit.name)
    if math.isinf(value):
        raise GoalRejected("%s velocity is infinite; refused, no motion" % limit.name)
    if value < 0:
        raise GoalRejected("%s velocity %.6f rad/s is negative (a speed limit: 0 = the configured maximum, "
                           "else > 0); refused, no motion" % (limit.name, value))
    if value > limit.max_velocity:
        raise GoalRejected("%s velocity %.6f rad/s (%.4f deg/s) is above the configured max_velocity %.6f rad/s "
                           "(%.4f deg/s); refused, no motion"
                           % (limit.name, value, math.degrees(value), limit.max_velocity,
                              math.degrees(limit.max_velocity)))
    return float(value) if value > 0 else limit.max_velocity


def check_velocities(limits, outer_velocity, inner_velocity):
    """(outer, inner) speeds of a move, resolved by check_velocity (0 = the configured maximum)."""
    return check_velocity(limits[0], outer_velocity), check_velocity(limits[1], inner_velocity)


class Backend:
    """Abstract turntable backend. All methods are called with the node's backend lock held."""

    kind = "abstract"

    def __init__(self, limits, clock):
        self.limits = tuple(limits)   # (AxisLimits outer, AxisLimits inner)
        self.clock = clock            # callable returning the current time in s

    # -- connection -------------------------------------------------------------------------
    def connect(self):
        """Open the connection; leaves the axes stopped. Raises BackendError/ConnectionLost."""
        raise NotImplementedError

    def close(self):
        raise NotImplementedError

    @property
    def connected(self):
        raise NotImplementedError

    def hardware_id(self):
        return self.kind

    def status(self):
        """A dict of strings for diagnostics."""
        return {}

    # -- motion -----------------------------------------------------------------------------
    def sample(self):
        """Read the encoders now; returns a Sample. Raises ConnectionLost / BackendError."""
        raise NotImplementedError

    def move(self, outer, inner, outer_velocity=0.0, inner_velocity=0.0):
        """Command an absolute move of both axes (rad), each no faster than its speed (rad/s; 0 = the
        configured max_velocity). Refuses unsafe targets and speeds with no motion."""
        check_target(self.limits, outer, inner)
        velocities = check_velocities(self.limits, outer_velocity, inner_velocity)
        self._move(float(outer), float(inner), velocities)

    def _move(self, outer, inner, velocities):
        """The move, checked: velocities = (outer, inner) rad/s, each in (0, max_velocity]."""
        raise NotImplementedError

    def stop(self):
        """Stop both axes (decelerating at the configured acceleration)."""
        raise NotImplementedError

    def take_faults(self):
        """Controller errors seen since the last call (list of messages); they abort a goal."""
        return []
