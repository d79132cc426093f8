"""
Trajectory points of a motion, and the trajectory_msgs/JointTrajectory of them.

No ROS client library: the builder of the message imports the message
packages (trajectory_msgs, builtin_interfaces) when first called.

A :class:`motion.Motion` is piecewise quadratic. The points are taken at
t = 0, at every segment boundary (the switching instants), every
``sample_period`` and at T, each with the exact position and velocity and
the acceleration (and effort) of the segment that starts at it. Between two
consecutive points the motion is one quadratic, so the cubic Hermite spline
through the positions and velocities (what joint_trajectory_controller does
with positions and velocities) reproduces it exactly. JTC's quintic spline
(with accelerations) needs the acceleration at both ends of a segment, and
the acceleration jumps at a switching: so every switching instant, and T,
is preceded by a point 1 ns earlier that carries the acceleration of the
segment ending there. Then the quintic reproduces the motion exactly too
(within the 1 ns segments it deviates by about |jump| * 1e-20 rad), and
JTC's linear interpolation of the efforts (trajectory.cpp) gives every
segment's torques over that segment, ramping to the next segment's within
the 1 ns before its point.

``time_from_start`` counts whole nanoseconds (builtin_interfaces/Duration,
:data:`tolerances.TRAJECTORY_RESOLUTION`): each point is stamped with its
instant rounded to the nanosecond. Switching instants that round to the same
nanosecond (segments shorter than the resolution, which the planners make
where two switchings nearly coincide, or a start a hair from one) give one
point, the state where the last of them starts the next segment, with that
segment's acceleration: the short segments merge into the next one (the
last into the one before, the first into the start). So every point is the
motion's exact state at an instant within half a nanosecond of its stamp,
the first point is the start at 0 and the last the end at rest; the times
strictly increase, and a point 1 ns before a switching is left out where the
point before is already there (switchings 1 ns apart). A motion shorter than
half a nanosecond ends at 1 ns. Every switching instant of the points is
thus less than 1 ns from the motion's. A controller that follows the points
(the spline, or the efforts: their 1 ns ramp acts as a switching 0.5 ns
before the point's stamp, itself within 0.5 ns of the instant) deviates from
the exact motion by at most J * 1 ns in velocity and J * 1 ns * T in
position, where J is the sum of the jumps of the acceleration (rad/s^2,
from and to rest included).
"""

import functools
import math
from typing import Any, Sequence, Tuple, TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.conventions import array_from_paper
from twolink_reach_ros.core.motion import FloatArray, Motion, PlannedMotion
from twolink_reach_ros.core.units import NS

if TYPE_CHECKING:                       # the message type, for the annotations only
    from trajectory_msgs.msg import JointTrajectory

#: Samples closer than this to a switching instant are dropped (s).
MIN_POINT_SPACING = tolerances.MIN_POINT_SPACING

#: How far into an arc of a full model's motion the acceleration at its start is taken (s).
ARC_START_OFFSET = 1e-11

#: The message's resolution (ns).
RESOLUTION_NS = round(tolerances.TRAJECTORY_RESOLUTION * NS)

#: The longest time_from_start a builtin_interfaces/Duration holds (int32 seconds): ns.
MAX_TIME_FROM_START_NS = (2 ** 31 - 1) * NS + NS - 1


class TrajectoryPoints:
    """
    The points of a trajectory, as arrays.

    ``times`` (s, n), ``time_ns`` (the same, integer ns, strictly
    increasing), ``positions``, ``velocities``, ``accelerations`` and
    ``efforts`` (n x 2, SI). The accelerations and efforts
    are those of the segment that starts at the point (zero at the last point).
    """

    __slots__ = ('times', 'time_ns', 'positions', 'velocities', 'accelerations', 'efforts')
    times: FloatArray
    time_ns: npt.NDArray[np.int64]
    positions: FloatArray
    velocities: FloatArray
    accelerations: FloatArray
    efforts: FloatArray

    def __len__(self) -> int:
        return len(self.times)


def duration_problem(T: float) -> str:
    """Return why a motion of ``T`` s cannot be sent as a JointTrajectory, or ''."""
    if T * NS <= MAX_TIME_FROM_START_NS:
        return ''
    return (f'the motion takes {T:.6g} s, longer than a trajectory can say: time_from_start '
            f'(builtin_interfaces/Duration) holds at most 2^31 s, {2 ** 31 / 3.15576e7:.0f} '
            'years')


def trajectory_points(motion: PlannedMotion, sample_period: float = 0.01,
                      convention: str = 'absolute') -> TrajectoryPoints:
    """
    Return the points of ``motion`` (see the module docstring) as TrajectoryPoints.

    ``sample_period`` 0 gives only the segment boundaries (the switching
    instants, t = 0 and T) and the points 1 ns before them; a period below
    the resolution samples every nanosecond. Positions, velocities and
    accelerations are in ``convention`` (conventions.py; the map is linear,
    so the motion between two points stays one quadratic); efforts are the
    joint torques M1, M2. Raises ValueError for a negative or NaN
    ``sample_period`` and for a motion longer than time_from_start holds
    (:func:`duration_problem`).

    A full model's motion (not a :class:`motion.Motion`: link 2 not
    balanced) is not one quadratic between two points: it is sampled at
    least every :func:`full_sample_period` (``sample_period`` when shorter),
    each point its state from the integration, the accelerations and efforts
    those at the point (of the arc that starts there). The efforts,
    interpolated linearly as JTC does, follow the torques of an arc that
    holds a velocity within tolerances.FULL_EFFORT of the torque limits.
    """
    if not sample_period >= 0.0:
        raise ValueError(f'sample_period must be >= 0, got {sample_period!r}')
    sample_period = point_spacing(motion, sample_period)
    bounds = np.asarray(motion.times, dtype=float)
    n = len(bounds) - 1                                 # segments
    T = float(bounds[-1])
    problem = duration_problem(T)
    if problem:
        raise ValueError(problem)
    stamps = np.rint(bounds * NS).astype(np.int64)
    if n:
        stamps[-1] = max(int(stamps[-1]), RESOLUTION_NS)    # a motion takes >= 1 ns
    # boundaries that share a stamp are one point: a group's first and last index
    rising = np.flatnonzero(stamps[1:] > stamps[:-1])
    first = np.concatenate(([0], rising + 1))
    last = np.append(rising, n)
    # its state: the start, the end, else where its last boundary starts the next
    # segment; its acceleration and effort that segment's (none after the end)
    state = last.copy()
    state[0] = 0
    # the points of each kind: (kind, stamps, where the state is taken: the boundary
    # or segment index, whose acceleration and effort, the time into that segment)
    parts = [(0, stamps[first], state, last, np.zeros(first.size))]
    # the point 1 ns before each later group, in the segment that ends there, unless
    # the point before is there already
    before = first[1:][stamps[first[1:]] - RESOLUTION_NS > stamps[first[1:] - 1]]
    parts.append((1, stamps[before] - RESOLUTION_NS, before - 1, before - 1, np.maximum(
        (bounds[before] - tolerances.TRAJECTORY_RESOLUTION) - bounds[before - 1], 0.0)))
    if T > 0.0 and sample_period > 0.0:
        samples = np.arange(0.0, T, max(sample_period, tolerances.TRAJECTORY_RESOLUTION))
        # keep the samples that are not too close to a boundary (0, switchings, T)
        near = np.searchsorted(bounds, samples)
        left = np.abs(samples - bounds[np.clip(near - 1, 0, n)])
        right = np.abs(bounds[np.clip(near, 0, n)] - samples)
        far = np.minimum(left, right) > MIN_POINT_SPACING
        samples = samples[far]
        segment = near[far] - 1                 # strictly inside it
        parts.append((2, np.rint(samples * NS).astype(np.int64), segment, segment,
                      samples - bounds[segment]))
    kind = np.concatenate([np.full(part[1].size, part[0]) for part in parts])
    stamp, index, rate, dt = (np.concatenate([part[i] for part in parts]) for i in (1, 2, 3, 4))
    # in time order; on one stamp (samples below 1 ns apart) the first wins
    order = np.lexsort((kind, stamp))
    stamp, index, rate, dt = stamp[order], index[order], rate[order], dt[order]
    keep = np.ones(stamp.size, dtype=bool)
    keep[1:] = stamp[1:] > stamp[:-1]
    stamp, index, rate, dt = stamp[keep], index[keep], rate[keep], dt[keep][:, None]
    if isinstance(motion, Motion):
        accelerations = np.zeros((n + 1, 2))
        efforts = np.zeros((n + 1, 2))
        if n:
            accelerations[:n] = motion.accelerations
            efforts[:n] = motion.torques
        p0 = np.asarray(motion.positions, dtype=float)[index]
        v0 = np.asarray(motion.velocities, dtype=float)[index]
        a0 = accelerations[index]                   # of the segment the state is taken in
        positions = p0 + v0 * dt + 0.5 * a0 * dt * dt
        velocities = v0 + a0 * dt
        point_accelerations, point_efforts = accelerations[rate], efforts[rate]
    else:
        positions, velocities, point_accelerations, point_efforts = _full_states(
            motion, bounds, index, rate, dt[:, 0])
    # the last point is the end at rest: every plan ends at rest, and JTC wants its
    # velocities exactly zero (a stop's integrated end holds rounding)
    velocities[-1] = 0.0
    points = TrajectoryPoints()
    points.time_ns = stamp
    points.times = stamp / NS
    points.positions = array_from_paper(positions, convention)
    points.velocities = array_from_paper(velocities, convention)
    points.accelerations = array_from_paper(point_accelerations, convention)
    points.efforts = point_efforts
    return points


def point_spacing(motion: PlannedMotion, sample_period: float) -> float:
    """
    Return the spacing (s) of the samples between the boundaries of ``motion``: 0 for none.

    ``sample_period`` for a :class:`motion.Motion`; for a full model's motion
    the shorter of it (when not 0) and :func:`full_sample_period`.
    """
    if isinstance(motion, Motion):
        return sample_period
    return min(sample_period or math.inf, full_sample_period(motion))


def full_sample_period(motion: PlannedMotion) -> float:
    """
    Return the longest spacing (s) of the points of a full model's motion.

    tolerances.FULL_SAMPLE_FRACTION of the arm's time scale sqrt(m2 L^2 / M2^0)
    (2.6), the time in which its dynamics change: JTC's quintic spline through
    points this far apart follows the motion within
    tolerances.FULL_INTERPOLATION (docs/nodes-and-messages.md).
    """
    return tolerances.FULL_SAMPLE_FRACTION * getattr(motion, 'time_scale', 1.0)


def _full_states(motion: PlannedMotion, bounds: FloatArray, index: npt.NDArray[np.intp],
                 rate: npt.NDArray[np.intp], dt: FloatArray
                 ) -> Tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """
    Return the points' positions, velocities, accelerations and efforts of a full motion.

    The state at the instant of each point (boundary ``index`` plus ``dt``), the
    acceleration and effort of segment ``rate`` there (at its start for a
    boundary's point; none after the end).
    """
    n = len(bounds) - 1
    instants = bounds[index] + dt
    positions, velocities, _ = motion.sample(instants)
    # (a boundary converted to seconds and back may round into the arc before it: the
    # acceleration of the arc that starts there is taken a hair after its start)
    first = bounds[np.minimum(rate, n)]
    inside = np.minimum(ARC_START_OFFSET, 0.5 * (bounds[np.minimum(rate + 1, n)] - first))
    at = np.maximum(instants, first + inside)
    _, _, accelerations = motion.sample(at)
    efforts = motion.efforts(at)
    ended = rate >= n
    accelerations[ended] = 0.0
    efforts[ended] = 0.0
    return positions, velocities, accelerations, efforts


def joint_trajectory(motion: PlannedMotion, joint_names: Sequence[str], sample_period: float = 0.0,
                     convention: str = 'absolute', goal_id: str = '', stamp_ns: int = 0,
                     effort: bool = False) -> 'JointTrajectory':
    """
    Return the trajectory_msgs/msg/JointTrajectory of ``motion`` (the paper's phi).

    The one builder of the message, the reach_server's and
    ``Plan.joint_trajectory``'s: the points of :func:`trajectory_points`
    (``sample_period`` s, in ``convention``) under ``joint_names`` (link 1
    first), ``header.frame_id`` ``goal_id``, ``header.stamp`` ``stamp_ns``
    (0: start on receipt), ``effort`` set only when asked for. Raises
    ValueError as trajectory_points does.
    """
    points = trajectory_points(motion, sample_period, convention)
    return trajectory_message(points, goal_id, stamp_ns, joint_names, effort)


def trajectory_message(points: TrajectoryPoints, goal_id: str, stamp_ns: int,
                       joint_names: Sequence[str], effort: bool = False) -> 'JointTrajectory':
    """
    Return the JointTrajectory of ``points`` (TrajectoryPoints).

    ``header.frame_id`` is ``goal_id``, ``header.stamp`` is ``stamp_ns``
    (0: start on receipt); ``effort`` is set only when asked for. The message
    packages are imported on first use: the rest of the core needs none.

    JointTrajectoryPoint() costs about 25 us (its constructor imports and
    builds a Duration it then replaces, wraps four arrays and checks its
    arguments): 500 points took longer than planning, sampling and
    serialising together. So each point is made without its constructor, its
    fields set through the generated setters with their checks off (the
    values are numpy's floats and ints), and then it checks later changes as
    a constructed one would (ROS_PYTHON_CHECK_FIELDS): the same message
    (test_trajectory_message.py) in 40 % of the time.
    """
    duration_type, trajectory_type, point_type, check = _message_types()
    msg = trajectory_type()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS)
    msg.header.frame_id = goal_id
    msg.joint_names = list(joint_names)
    positions = points.positions.tolist()
    velocities = points.velocities.tolist()
    accelerations = points.accelerations.tolist()
    efforts = points.efforts.tolist() if effort else None
    new_point, new_duration = point_type.__new__, duration_type.__new__
    result = []
    for i, ns in enumerate(points.time_ns.tolist()):
        point = new_point(point_type)
        point._check_fields = False
        point.positions = positions[i]
        point.velocities = velocities[i]
        point.accelerations = accelerations[i]
        point.effort = efforts[i] if efforts is not None else ()
        duration = new_duration(duration_type)
        duration._check_fields = False
        duration.sec, duration.nanosec = divmod(ns, NS)
        duration._check_fields = check
        point.time_from_start = duration
        point._check_fields = check
        result.append(point)
    msg.points = result
    return msg


@functools.cache
def _message_types() -> Tuple[Any, Any, Any, bool]:
    """
    Return the message types and what their constructors set as ``_check_fields``.

    Imported on first use (ROS_PYTHON_CHECK_FIELDS=1: a constructed message
    checks every field it is given later).
    """
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    return Duration, JointTrajectory, JointTrajectoryPoint, JointTrajectoryPoint()._check_fields
