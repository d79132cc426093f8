"""
Trajectory points of a plan, for trajectory_msgs/JointTrajectory (no ROS).

A plan (RelayPlan or any object with the same segment fields ``times``,
``torques``, ``accelerations``, ``positions``, ``velocities``) is piecewise
quadratic. The points are taken at t = 0, at every segment boundary (the
switching instants), every ``sample_period`` and at T. Between two
consecutive points the motion is one quadratic, so the cubic Hermite spline
through the points' positions and velocities (what joint_trajectory_controller
does with positions and velocities) reproduces it exactly.
"""

import numpy as np

#: Samples closer than this to a switching instant are dropped (s): 1 us,
#: far above the 1 ns resolution of builtin_interfaces/Duration.
MIN_POINT_SPACING = 1e-6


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


def sample_states(plan, times):
    """
    Exact positions, velocities and accelerations of ``plan`` at ``times`` (s).

    Returns three (n x 2) arrays; at or after T the arm rests at the target.
    """
    times = np.asarray(times, dtype=float)
    bounds = np.asarray(plan.times)
    n_segments = len(plan.torques)
    positions = np.empty((times.size, 2))
    velocities = np.zeros((times.size, 2))
    accelerations = np.zeros((times.size, 2))
    if n_segments == 0:
        positions[:] = plan.positions[0]
        return positions, velocities, accelerations
    index = np.clip(np.searchsorted(bounds, times, side='right') - 1, 0, n_segments - 1)
    moving = times < plan.T
    dt = (times - bounds[index])[:, None]
    p0 = np.asarray(plan.positions)[index]
    v0 = np.asarray(plan.velocities)[index]
    a0 = np.asarray(plan.accelerations)[index]
    positions[:] = p0 + v0 * dt + 0.5 * a0 * dt * dt
    velocities[:] = v0 + a0 * dt
    accelerations[:] = a0
    positions[~moving] = plan.positions[-1]
    velocities[~moving] = 0.0
    accelerations[~moving] = 0.0
    return positions, velocities, accelerations


def trajectory_points(plan, sample_period=0.01):
    """Return the points of ``plan`` (see the module docstring) as TrajectoryPoints."""
    if not sample_period > 0.0:
        raise ValueError(f'sample_period must be positive, got {sample_period!r}')
    bounds = np.asarray(plan.times, dtype=float)
    T = plan.T
    samples = np.arange(0.0, T, sample_period) if T > 0.0 else np.zeros(0)
    # keep the samples that are not too close to a boundary (0, switchings, T)
    near = np.searchsorted(bounds, samples)
    left = np.abs(samples - bounds[np.clip(near - 1, 0, len(bounds) - 1)])
    right = np.abs(bounds[np.clip(near, 0, len(bounds) - 1)] - samples)
    samples = samples[np.minimum(left, right) > MIN_POINT_SPACING]
    times = np.union1d(bounds, samples)
    # builtin_interfaces/Duration counts nanoseconds: keep the stamps strictly
    # increasing by dropping interior points that fall on the same nanosecond
    ns = np.round(times * 1e9).astype(np.int64)
    keep = np.ones(times.size, dtype=bool)
    keep[1:-1] = (ns[1:-1] > ns[:-2]) & (ns[1:-1] < ns[-1])
    times, ns = times[keep], ns[keep]
    points = TrajectoryPoints()
    points.times = times
    points.time_ns = ns
    points.positions, points.velocities, points.accelerations = sample_states(plan, times)
    efforts = np.zeros((times.size, 2))
    if plan.torques:
        index = np.clip(np.searchsorted(bounds, times, side='right') - 1, 0,
                        len(plan.torques) - 1)
        efforts[:] = np.asarray(plan.torques)[index]
        efforts[times >= T] = 0.0
    points.efforts = efforts
    # the last point is the target at rest
    points.positions[-1] = plan.positions[-1]
    return points
