"""
One motion type for every plan: piecewise-constant torques, exact state (no ROS).

A :class:`Motion` is what every planner of the package produces (the
paper's relay, the velocity-limited plan, plans from a moving start, the
minimum-time stop), in the manner of Ruckig's split into input, trajectory
and result: the planners take their input (start, start velocity, target),
return a Motion (the trajectory), and the verdict record (the result) is
built from both.

Under torques that are constant on each segment, (2.1) gives constant
accelerations, so positions are quadratic and velocities linear on each
segment: the state at any instant is exact. All fields are SI and in the
paper's absolute angles phi1, phi2 (section 2).
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
from typing import Mapping, Protocol, Sequence, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_reach_ros.core import tolerances

if TYPE_CHECKING:                       # for the annotations only: nothing of it runs here
    from twolink_reach_ros.core.params import Arm

#: (phi1, phi2), (phi1', phi2'), (M1, M2), ...: one value per joint or drive.
Pair = tuple[float, float]

#: The switching instants and the torque values of each drive ('M1', 'M2').
Switching = tuple[dict[str, tuple[float, ...]], dict[str, tuple[float, ...]]]

#: The arrays of :meth:`Motion.sample` and :meth:`Motion.efforts` (n x 2, SI).
FloatArray = NDArray[np.float64]


class PlannedMotion(Protocol):
    """
    What every planned motion answers: a :class:`Motion`, or a full model's (full_planner).

    The full model's (link 2 not balanced) is not piecewise quadratic: its
    state comes from an integration with error control; the members below
    mean the same in both (SI units, the paper's phi; ``times`` the segment
    or arc boundaries, at rest after T).
    """

    @property
    def times(self) -> tuple[float, ...]: ...

    @property
    def T(self) -> float: ...

    @property
    def start(self) -> Pair: ...

    @property
    def start_velocity(self) -> Pair: ...

    @property
    def end(self) -> Pair: ...

    def state(self, t: float) -> tuple[Pair, Pair, Pair]: ...

    def sample(self, times: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]: ...

    def efforts(self, times: ArrayLike) -> FloatArray: ...

    def torques_at(self, t: float) -> Pair: ...

    def peak_velocity(self) -> Pair: ...

    def segments(self) -> Sequence[Sequence[float | None]]: ...

    def switching(self, scale: Pair = (1.0, 1.0)) -> tuple[
            Mapping[str, tuple[float, ...]], Mapping[str, tuple[float | None, ...]]]: ...


class Ends:
    """
    The ends of a motion, from its boundary tuples: ``T``, ``start``, ``start_velocity``, ``end``.

    Shared by :class:`Motion` and the full model's motion (full_planner.FullMotion).
    """

    times: tuple[float, ...]
    positions: tuple[Pair, ...]
    velocities: tuple[Pair, ...]

    @property
    def T(self) -> float:
        """Duration of the motion (s)."""
        return self.times[-1]

    @property
    def start(self) -> Pair:
        """The position at 0 (rad)."""
        return self.positions[0]

    @property
    def start_velocity(self) -> Pair:
        """The velocity at 0 (rad/s)."""
        return self.velocities[0]

    @property
    def end(self) -> Pair:
        """The position at T (rad), where the arm rests."""
        return self.positions[-1]


@dataclass(frozen=True)
class Motion(Ends):
    """
    A motion under piecewise-constant torques, from its start (t = 0) to T.

    ``times``: the segment boundaries 0 = t_0 < ... < t_n = T (s);
    ``torques``: (M1, M2) on each of the n segments (N m);
    ``accelerations``: (phi1'', phi2'') on each segment (rad/s^2);
    ``positions``, ``velocities``: at each of the n + 1 boundaries
    (rad, rad/s). Before 0 the arm holds its start state's position, after
    T it rests at the end position (the end velocity of every motion the
    planners make is zero).
    """

    times: tuple[float, ...]
    torques: tuple[Pair, ...]
    accelerations: tuple[Pair, ...]
    positions: tuple[Pair, ...]
    velocities: tuple[Pair, ...]

    def state(self, t: float) -> tuple[Pair, Pair, Pair]:
        """
        Return (positions, velocities, accelerations) at ``t`` seconds, exactly.

        Before 0: the start position with the start velocity and no
        acceleration (the plan has not begun); at or after T: the end at rest.
        Raises TypeError for a ``t`` that is not a real number and ValueError
        for NaN.
        """
        i = self._segment(t)
        if i < 0:
            return self.positions[0], self.velocities[0], (0.0, 0.0)
        if i >= len(self.torques):
            return self.positions[-1], self.velocities[-1], (0.0, 0.0)
        dt = t - self.times[i]
        (p1, p2), (v1, v2), (a1, a2) = (self.positions[i], self.velocities[i],
                                        self.accelerations[i])
        return ((p1 + v1 * dt + 0.5 * a1 * dt * dt, p2 + v2 * dt + 0.5 * a2 * dt * dt),
                (v1 + a1 * dt, v2 + a2 * dt), (a1, a2))

    def torques_at(self, t: float) -> Pair:
        """
        Return the torques (M1, M2) (N m) applied at ``t`` seconds.

        Those of the segment that holds ``t``: at a boundary the segment that
        starts there (right-continuous, as the accelerations of
        :meth:`state`); before 0 and at or after T none, (0, 0), where
        :meth:`state` has no acceleration. Checks ``t`` as :meth:`state`.
        """
        i = self._segment(t)
        if 0 <= i < len(self.torques):
            return self.torques[i]
        return 0.0, 0.0

    def _segment(self, t: float) -> int:
        """
        Return the index of the segment that holds ``t`` (s): [t_i, t_i+1).

        -1 before 0 and n (the number of segments) at or after T. The one
        check of an instant: TypeError for a ``t`` that is not a real number
        (an array too: one instant at a time, :meth:`sample` takes many),
        ValueError for NaN.
        """
        try:
            if t < 0.0:
                return -1
            if t >= self.T:
                return len(self.torques)
        except (TypeError, ValueError):         # ValueError: an array's truth value
            shown = ' '.join(repr(t).split())   # one line, an array's too
            raise TypeError(f't must be a real number of seconds, got {type(t).__name__} '
                            f'{shown}') from None
        if t != t:
            raise ValueError(f't must be a number of seconds, got {t!r}')
        return bisect_right(self.times, t) - 1

    def sample(self, times: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """
        Exact positions, velocities and accelerations at ``times`` (s), vectorised.

        Returns three (n x 2) arrays, as :meth:`state` at each instant: before
        0 the start position and velocity, at or after T the end at rest, the
        accelerations those of the segment that holds the instant (zero outside).
        """
        instants = np.asarray(times, dtype=float)
        positions = np.empty((instants.size, 2))
        velocities = np.empty((instants.size, 2))
        accelerations = np.zeros((instants.size, 2))
        if not self.torques:
            positions[:] = self.positions[0]
            velocities[:] = self.velocities[0]
            return positions, velocities, accelerations
        index = self.segment_indices(instants)
        dt = (instants - np.asarray(self.times)[index])[:, None]
        p0 = np.asarray(self.positions)[index]
        v0 = np.asarray(self.velocities)[index]
        a0 = np.asarray(self.accelerations)[index]
        positions[:] = p0 + v0 * dt + 0.5 * a0 * dt * dt
        velocities[:] = v0 + a0 * dt
        accelerations[:] = a0
        before = instants < 0.0
        positions[before] = self.positions[0]
        velocities[before] = self.velocities[0]
        accelerations[before] = 0.0
        after = instants >= self.T
        positions[after] = self.positions[-1]
        velocities[after] = self.velocities[-1]
        accelerations[after] = 0.0
        return positions, velocities, accelerations

    def segment_indices(self, times: ArrayLike) -> NDArray[np.intp]:
        """Return the index of the segment that holds each instant (clamped)."""
        return np.clip(np.searchsorted(np.asarray(self.times), times, side='right') - 1,
                       0, max(len(self.torques) - 1, 0))

    def efforts(self, times: ArrayLike) -> FloatArray:
        """
        Return the torques (N m) applied at ``times``, vectorised: :meth:`torques_at` of each.

        An (n x 2) array; zero before 0 and at or after T.
        """
        instants = np.asarray(times, dtype=float)
        result = np.zeros((instants.size, 2))
        if self.torques:
            result[:] = np.asarray(self.torques)[self.segment_indices(instants)]
            result[(instants < 0.0) | (instants >= self.T)] = 0.0
        return result

    def peak_velocity(self) -> Pair:
        """
        Max |velocity| of each joint over the motion (rad/s).

        Velocities are piecewise linear, so the maxima are at segment
        boundaries: this evaluates them all (docs/paper-notes.md, N5).
        """
        w1 = max(abs(v[0]) for v in self.velocities)
        w2 = max(abs(v[1]) for v in self.velocities)
        return w1, w2

    def after(self, t: float) -> Motion:
        """
        Return the rest of the motion from ``t`` on, as a motion starting at 0 (exact).

        Before 0 it is the whole motion; at or after T a zero-length motion at the end.
        """
        if t <= 0.0 or not self.torques:
            return self
        if t >= self.T:
            return at_rest(self.end)
        i = int(self.segment_indices([t])[0])
        position, velocity, _ = self.state(t)
        times = (0.0,) + tuple(x - t for x in self.times[i + 1:])
        return Motion(times=times, torques=self.torques[i:],
                      accelerations=self.accelerations[i:],
                      positions=(position,) + self.positions[i + 1:],
                      velocities=(velocity,) + self.velocities[i + 1:])

    def segments(self) -> list[list[float]]:
        """Return the controls as ``[[t_start, M1, M2], ...]`` (s from the start, N m)."""
        return [[t, m1, m2] for t, (m1, m2) in zip(self.times, self.torques)]

    def switching(self, scale: Sequence[float] = (1.0, 1.0)) -> Switching:
        """
        Return (switching_times, torque_values) per drive, derived from the segments.

        ``switching_times``: ``{'M1': (...), 'M2': (...)}``, the instants (s)
        where that drive's torque changes value; ``torque_values``: the
        values in between (one more than instants). ``scale`` is the torque
        unit of each drive, for the relative SWITCH tolerance.
        """
        times: dict[str, list[float]] = {'M1': [], 'M2': []}
        values: dict[str, list[float]] = {'M1': [0.0], 'M2': [0.0]}
        if self.torques:
            values = {'M1': [self.torques[0][0]], 'M2': [self.torques[0][1]]}
        for i in range(1, len(self.torques)):
            for key, j in (('M1', 0), ('M2', 1)):
                if abs(self.torques[i][j] - self.torques[i - 1][j]) > (
                        tolerances.SWITCH * scale[j]):
                    times[key].append(self.times[i])
                    values[key].append(self.torques[i][j])
        return ({k: tuple(v) for k, v in times.items()},
                {k: tuple(v) for k, v in values.items()})


class TimeOptimalPlan:
    """
    The result of a minimum-time planner under torque and velocity limits (SI units).

    Both the rest-to-rest planner (:mod:`velocity_limited`) and the planner
    from a moving start (:mod:`moving_start`) return it:

    - ``motion``: the exact :class:`Motion`; ``T`` its duration, the minimum
      time under the torque and velocity limits (s);
    - ``start``, ``start_velocity``, ``target``: the problem (rad, rad/s);
    - ``T_unconstrained``: the minimum time under the torque limits alone
      (s; the paper's T* (3.3)/(3.6) for a rest start, also ``T_star``);
    - ``min_time_attainable``: T == T_unconstrained within tolerances.ATTAINABLE;
    - ``critical``: what binds: 'psi', 'phi2' or 'phi1' (a face of the
      reachable set: that coordinate at its largest velocity profile), 'arc'
      (a coordinate traded against phi1), 'rest' for no motion; '/relay' is
      appended when the paper's relay is the motion;
    - ``switching_times``, ``torque_values``: per drive, the instants (s)
      where the torque changes value and the values in between (N m);
      ``switching_count``: their total, an instant where both torques change
      counting twice (the paper's total number of switchings);
    - ``end_error``: the largest deviation (rad, rad/s) of the integrated end
      state from the target at rest, before it is set exactly;
    - ``region``: 'Phi0', 'Phi1' or 'Phi2' of section 3 (rest starts; else None).

    The planner hands over its dimensionless controls (segment bounds and
    (M1, M2) on each, 2.6); the Motion, the switchings and the end error
    are derived from them when first asked for (by :func:`integrate`, so
    they are the same numbers as if built at once). The fields are read-only.
    """

    __slots__ = ('parameters', 'start', 'start_velocity', 'target', 'T_unconstrained',
                 'min_time_attainable', 'critical', 'region', 'T', '_bounds', '_controls',
                 '_motion', '_end_error', '_switching')

    def __init__(self, parameters: Arm, start: Pair, start_velocity: Pair, target: Pair,
                 T_unconstrained: float, min_time_attainable: bool, critical: str,
                 bounds: Sequence[float] = (0.0,), controls: Sequence[Pair] = (),
                 region: str | None = None, motion: Motion | None = None,
                 switching: Switching | None = None) -> None:
        self.parameters = parameters
        self.start = start
        self.start_velocity = start_velocity
        self.target = target
        self.T_unconstrained = T_unconstrained
        self.min_time_attainable = min_time_attainable
        self.critical = critical
        self.region = region
        self._bounds = bounds
        self._controls = controls
        self._motion = motion
        self._end_error: float | None = None if motion is None else 0.0
        self._switching = switching
        if motion is not None:
            self.T = motion.T
        elif controls:
            self.T = bounds[-1] * parameters.time_scale          # integrate's last time
        else:
            self.T = 0.0

    @property
    def motion(self) -> Motion:
        """Return the exact :class:`Motion` (integrated from the controls when first asked)."""
        if self._motion is None:
            self._motion, self._end_error = self._build()
        return self._motion

    @property
    def end_error(self) -> float:
        """Return how far the integration ended from the target at rest (rad, rad/s)."""
        if self._end_error is None:
            self._motion, self._end_error = self._build()
        return self._end_error

    def _build(self) -> tuple[Motion, float]:
        """Return the Motion of the controls and its end error (integrate's)."""
        if self._controls:
            return integrate(self.parameters, self.start, self._bounds, self._controls,
                             start_velocity=self.start_velocity, target=self.target)
        return at_rest(self.start), 0.0

    @property
    def switching_times(self) -> dict[str, tuple[float, ...]]:
        """Return the instants (s) where each drive's torque changes value."""
        return self._switchings()[0]

    @property
    def torque_values(self) -> dict[str, tuple[float, ...]]:
        """Return each drive's torque values between its switchings (N m)."""
        return self._switchings()[1]

    @property
    def switching_count(self) -> int:
        """Return the switchings of both drives (an instant where both change counts twice)."""
        times = self._switchings()[0]
        return len(times['M1']) + len(times['M2'])

    @property
    def T_star(self) -> float:
        """Return the paper's name of T_unconstrained for a rest start."""
        return self.T_unconstrained

    def _switchings(self) -> Switching:
        if self._switching is None:
            p = self.parameters
            self._switching = self.motion.switching((p.max_torque1, p.max_torque2))
        return self._switching

    def __repr__(self) -> str:
        return (f'TimeOptimalPlan(start={self.start}, start_velocity={self.start_velocity}, '
                f'target={self.target}, T={self.T!r}, critical={self.critical!r})')


def at_rest(position: Sequence[float]) -> Motion:
    """Return a motion of zero length: the arm stays at ``position``."""
    point = (float(position[0]), float(position[1]))
    return Motion(times=(0.0,), torques=(), accelerations=(), positions=(point,),
                  velocities=((0.0, 0.0),))


def integrate(parameters: Arm, start: Sequence[float], bounds: Sequence[float],
              controls: Sequence[Pair], start_velocity: Sequence[float] = (0.0, 0.0),
              target: Sequence[float] | None = None) -> tuple[Motion, float]:
    """
    Build the Motion of dimensionless controls by exact integration of (2.7).

    ``bounds`` are the dimensionless segment boundaries (times / time_scale)
    and ``controls`` the dimensionless (M1, M2) on each segment (2.6);
    zero-length segments are dropped. ``start`` (rad) and
    ``start_velocity`` (rad/s) are SI. When ``target`` is given the end is
    set exactly to the target at rest, after integration reached it up to
    rounding. Returns (motion, end_error): how far the integration itself
    ended from the target at rest (the largest of the position errors, rad,
    and the velocities, rad/s; 0 without a target).
    """
    p = parameters
    tau = p.time_scale
    inv_tau2 = 1.0 / (tau * tau)
    inv_J, inv_I2, torque_unit = 1.0 / p.J, 1.0 / p.I2, p.max_torque2
    x1, x2 = float(start[0]), float(start[1])
    v1, v2 = start_velocity[0] * tau, start_velocity[1] * tau     # (2.6)
    times = [0.0]
    positions = [(x1, x2)]
    velocities = [(float(start_velocity[0]), float(start_velocity[1]))]
    torques: list[Pair] = []
    accelerations: list[Pair] = []
    for i, (m1, m2) in enumerate(controls):
        h = bounds[i + 1] - bounds[i]
        if h <= 0.0:
            continue
        c1 = (m1 - m2) * inv_J                     # (2.7)
        c2 = m2 * inv_I2
        x1 += v1 * h + 0.5 * c1 * h * h
        x2 += v2 * h + 0.5 * c2 * h * h
        v1 += c1 * h
        v2 += c2 * h
        torques.append((m1 * torque_unit, m2 * torque_unit))
        accelerations.append((c1 * inv_tau2, c2 * inv_tau2))
        times.append(bounds[i + 1] * tau)
        positions.append((x1, x2))
        velocities.append((v1 / tau, v2 / tau))
    end_error = 0.0
    if target is not None:
        end = (float(target[0]), float(target[1]))
        end_error = max(abs(x1 - end[0]), abs(x2 - end[1]), abs(v1 / tau), abs(v2 / tau))
        positions[-1] = end
        velocities[-1] = (0.0, 0.0)
        if torques:
            times[-1] = bounds[-1] * tau
    return Motion(times=tuple(times), torques=tuple(torques),
                  accelerations=tuple(accelerations), positions=tuple(positions),
                  velocities=tuple(velocities)), end_error
