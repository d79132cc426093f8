"""
Trajectory points of a motion, for trajectory_msgs/JointTrajectory (no ROS).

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
(within the 1 ns segments it deviates by about |jump| * 1e-20 rad), and a
zero-order hold of the points' accelerations or efforts (the simulator)
applies every segment's torques over exactly that segment.
"""

import numpy as np

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.conventions import array_from_paper

#: Samples closer than this to a switching instant are dropped (s).
MIN_POINT_SPACING = tolerances.MIN_POINT_SPACING


class TrajectoryPoints:
    """
    The points of a trajectory, as arrays.

    ``times`` (s, n), ``time_ns`` (the same, integer ns, strictly
    increasing), ``positions``, ``velocities``, ``accelerations`` and
    ``efforts`` (n x 2, SI). The accelerations and efforts
    are those of the segment that starts at the point (zero at the last point).
    """

    __slots__ = ('times', 'time_ns', 'positions', 'velocities', 'accelerations', 'efforts')

    def __len__(self):
        return len(self.times)


def trajectory_points(motion, sample_period=0.01, convention='absolute'):
    """
    Return the points of ``motion`` (see the module docstring) as TrajectoryPoints.

    ``sample_period`` 0 gives only the segment boundaries (the switching
    instants, t = 0 and T) and the points 1 ns before them. Positions,
    velocities and accelerations are in ``convention`` (conventions.py; the
    map is linear, so the motion between two points stays one quadratic);
    efforts are the joint torques M1, M2.
    """
    if not sample_period >= 0.0:
        raise ValueError(f'sample_period must be >= 0, got {sample_period!r}')
    bounds = np.asarray(motion.times, dtype=float)
    T = motion.T
    if T > 0.0 and sample_period > 0.0:
        samples = np.arange(0.0, T, sample_period)
    else:
        samples = np.zeros(0)
    # keep the samples that are not too close to a boundary (0, switchings, T)
    near = np.searchsorted(bounds, samples)
    left = np.abs(samples - bounds[np.clip(near - 1, 0, len(bounds) - 1)])
    right = np.abs(bounds[np.clip(near, 0, len(bounds) - 1)] - samples)
    samples = samples[np.minimum(left, right) > MIN_POINT_SPACING]
    # builtin_interfaces/Duration counts nanoseconds: (sample time, stamp) pairs
    bound_ns = np.round(bounds * 1e9).astype(np.int64)
    times = [bounds, samples, bounds[1:] - 1e-9]
    stamps = [bound_ns, np.round(samples * 1e9).astype(np.int64), bound_ns[1:] - 1]
    times = np.concatenate(times)
    ns = np.concatenate(stamps)
    order = np.lexsort((-np.concatenate([np.ones(len(bounds)), np.zeros(len(ns) - len(bounds))]),
                        ns))
    times, ns = times[order], ns[order]
    # strictly increasing stamps: a boundary wins over a sample or a point before it
    keep = np.ones(times.size, dtype=bool)
    keep[1:] = ns[1:] > ns[:-1]
    times, ns = times[keep], ns[keep]
    keep = (ns <= bound_ns[-1])
    times, ns = times[keep], ns[keep]
    points = TrajectoryPoints()
    points.times = ns / 1e9
    points.time_ns = ns
    positions, velocities, accelerations = motion.sample(times)
    # the last point is the end at rest: every plan ends at rest, and JTC wants its
    # velocities exactly zero (a stop's integrated end holds rounding)
    positions[-1] = motion.end
    velocities[-1] = 0.0
    accelerations[-1] = 0.0
    points.positions = array_from_paper(positions, convention)
    points.velocities = array_from_paper(velocities, convention)
    points.accelerations = array_from_paper(accelerations, convention)
    points.efforts = motion.efforts(times)
    return points
