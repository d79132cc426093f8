"""
The simulator's decisions, without ROS: trajectories in, integrated states and statuses out.

A :class:`ReceivedTrajectory` is a JointTrajectory as joint_trajectory_controller
(JTC) reads it: validated by the rules of JTC's ``validate_trajectory_msg``
(joint names, at least one point, strictly increasing ``time_from_start``,
sizes, the last point at rest, not ending in the past), and interpolated as JTC
does (per segment: quintic with positions, velocities and accelerations,
cubic with positions and velocities, linear with positions only).

:class:`SimulatorCore` executes them on a :class:`plant.Plant` the way JTC
replaces trajectories: a trajectory whose ``header.stamp`` is zero starts
at the first integration step at or after its arrival, where JTC first
samples it (its trajectory_start_time_ is that sample time): after a stall
of the node, not at the last step before, whose state was published before
the trajectory (or even its goal) was sent. One stamped in the future
replaces, from that instant, whatever would run then: the running one (the
old goal ends ``preempted`` there) and those waiting for a later start
(those waiting for an earlier start, or for the same instant, still start
then, each replacing the one before: every goal gets its statuses). (JTC
itself replaces the running one at its first update after the arrival and
blends from the arm's state to the first point at the stamp; that blend
stays within 1e-4 rad of the running plan at the default preempt_lead,
docs/real-arm.md.) One stamped in the past starts at the point matching now. A
trajectory that replaces one of the same goal id continues its motion (a
streamed target): no ``preempted`` and no second ``moving``, and no
``done`` for one that ends while the next of its goal waits for its start.
At its start instant the trajectory's desired position must match the
simulated state within ``trajectory_start_tolerance`` (any joint), else it
is refused with an ``aborted`` status and the running motion goes on; one
that arrives after its start is compared with the desired position then of
the trajectory that ran then (still running, or ended since: its last point
after its end), from which it was planned.

A stamped trajectory should arrive before its stamp: JTC samples one that
comes late inside the segment that holds "now", without blending from the
current state. Every status counts the late ones so far
(``late_trajectories``), the ``moving`` status says how late its own
trajectory came (``lateness``, negative when early), and the node logs each
late one. The torques are the trajectory's efforts as JTC samples them
(linear in time between two points, from the torques at the switch to the
first point, the last point's after the end) or, without efforts, the
feed-forward torques of the model's inverse dynamics from the accelerations
(exact for the piecewise-constant relay; with the arm's com_offset not zero
its full model's of the spline's state, exact on the full model's arcs at a
torque bound); with ``controller: pd`` a PD term on the joint
angles is added every integration step, as a JTC with an effort interface
and PID gains does, and after the end the last point is held. Torques that
change within a segment are taken at the middle of each integration step.
Times are integer nanoseconds of the simulated clock.
"""

from bisect import bisect_right
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, overload, Self, TypeAlias

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core.conventions import (array_to_paper, from_paper, to_paper,
                                                Values)
from twolink_reach_ros.core.dynamics import ArmState, clip_torques
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.plant import (model_inverse_dynamics, nominal_inverse_dynamics,
                                          Plant, PlantModel)
from twolink_reach_ros.core.records import StatusRecord
from twolink_reach_ros.core.units import NS

FloatArray: TypeAlias = npt.NDArray[np.float64]
#: One point of a JointTrajectory: (positions, velocities, accelerations, effort,
#: time_from_start in ns), each list in the message's joint order (empty when not given).
Point: TypeAlias = tuple[Sequence[float], Sequence[float], Sequence[float], Sequence[float],
                         int]
#: A state of a spline: positions, velocities, accelerations (2 each).
SplineState: TypeAlias = tuple[FloatArray, FloatArray, FloatArray]
#: The state at the switch to a trajectory: positions, velocities (paper's phi).
Before: TypeAlias = tuple[Sequence[float], Sequence[float]]


class TrajectoryError(ValueError):
    """A trajectory that JTC's rules refuse; the text says why, on one line."""


@overload
def _pairs(rows: Sequence[Sequence[float]], name: str, index: Sequence[int],
           required: Literal[True]) -> FloatArray: ...


@overload
def _pairs(rows: Sequence[Sequence[float]], name: str, index: Sequence[int],
           required: bool = False) -> FloatArray | None: ...


def _pairs(rows: Sequence[Sequence[float]], name: str, index: Sequence[int],
           required: bool = False) -> FloatArray | None:
    """Return the (n x 2) array of one field of the points, or None when all are empty."""
    sizes = {len(row) for row in rows}
    if sizes == {0} and not required:
        return None
    if sizes != {2}:
        raise TrajectoryError(f'every point needs {name} of both joints (or none at all), '
                              f'got sizes {sorted(sizes)}')
    return np.array([[row[index[0]], row[index[1]]] for row in rows], dtype=float)


@dataclass(frozen=True)
class ReceivedTrajectory:
    """
    A validated trajectory in the paper's angles, relative to its own start (SI, ns).

    ``times_ns``: time_from_start of each point; ``positions`` (n x 2),
    ``velocities``, ``accelerations`` (n x 2 or None), ``efforts`` (n x 2
    joint torques or None).
    """

    goal_id: str
    stamp_ns: int
    times_ns: tuple[int, ...]
    positions: FloatArray
    velocities: FloatArray | None
    accelerations: FloatArray | None
    efforts: FloatArray | None

    @classmethod
    def from_message(cls, goal_id: str, stamp_ns: int, msg_joint_names: Iterable[str],
                     points: Sequence[Point], joint_names: Sequence[str],
                     convention: str) -> Self:
        """
        Return the trajectory of a JointTrajectory's fields, validated by JTC's rules.

        ``points`` are (positions, velocities, accelerations, effort,
        time_from_start_ns) per point, in the message's joint order and
        ``convention``. Raises TrajectoryError.
        """
        names = list(msg_joint_names)
        if len(names) != len(set(names)) or sorted(names) != sorted(joint_names):
            raise TrajectoryError(f'joint_names {names} are not {list(joint_names)}')
        if not points:
            raise TrajectoryError('no points')
        index = [names.index(n) for n in joint_names]
        times = [int(p[4]) for p in points]
        if any(b <= a for a, b in zip(times, times[1:])) or times[0] < 0:
            raise TrajectoryError('time_from_start is not strictly increasing')
        positions = _pairs([p[0] for p in points], 'positions', index, required=True)
        velocities = _pairs([p[1] for p in points], 'velocities', index)
        accelerations = _pairs([p[2] for p in points], 'accelerations', index)
        efforts = _pairs([p[3] for p in points], 'effort', index)
        if accelerations is not None and velocities is None:
            raise TrajectoryError('accelerations without velocities: JTC interpolates nothing')
        if velocities is not None and np.any(velocities[-1] != 0.0):
            raise TrajectoryError('the last point must be at rest (velocities exactly zero)')
        if not (np.all(np.isfinite(positions)) and all(
                a is None or np.all(np.isfinite(a))
                for a in (velocities, accelerations, efforts))):
            raise TrajectoryError('a point holds a value that is not finite')
        return cls(goal_id, int(stamp_ns), tuple(times), array_to_paper(positions, convention),
                   None if velocities is None else array_to_paper(velocities, convention),
                   None if accelerations is None else array_to_paper(accelerations,
                                                                     convention),
                   efforts)

    @property
    def duration_ns(self) -> int:
        return self.times_ns[-1]

    def segment(self, t_ns: int) -> int:
        """Return the index of the point that starts the segment holding ``t_ns``."""
        return max(0, bisect_right(self.times_ns, t_ns) - 1)

    def desired(self, t_ns: int, before: Before | None = None) -> SplineState:
        """
        Return the desired positions, velocities and accelerations at ``t_ns``, as JTC.

        Before the first point JTC blends from the state at the switch
        (``before``: positions, velocities) to the first point; after the
        last it holds the last point.
        """
        times = self.times_ns
        if t_ns >= times[-1]:
            return self.positions[-1], np.zeros(2), np.zeros(2)
        if t_ns < times[0]:
            if before is None or times[0] == 0:
                return self.positions[0], np.zeros(2), np.zeros(2)
            a = (np.asarray(before[0]), np.asarray(before[1]), np.zeros(2))
            b = self._point(0)
            return _spline(a, b, times[0] / NS, t_ns / NS,
                           self.velocities is not None, self.accelerations is not None)
        i = self.segment(t_ns)
        h = (times[i + 1] - times[i]) / NS
        return _spline(self._point(i), self._point(i + 1), h, (t_ns - times[i]) / NS,
                       self.velocities is not None, self.accelerations is not None)

    def _point(self, i: int) -> SplineState:
        zero = np.zeros(2)
        return (self.positions[i],
                self.velocities[i] if self.velocities is not None else zero,
                self.accelerations[i] if self.accelerations is not None else zero)

    def feedforward(self, arm: Arm, t_ns: int,
                    before: Sequence[float] = (0.0, 0.0)) -> tuple[float, float]:
        """
        Return the feed-forward torques (M1, M2) at ``t_ns``.

        With efforts, JTC's (trajectory.cpp, interpolate_between_points): the
        efforts of the two points around ``t_ns`` interpolated linearly in
        time, before the first point from the torques at the switch
        (``before``: JTC reads its effort command), after the last the last
        point's. Without efforts (zero before the first point and after the
        last), the model's inverse dynamics (2.1) of the accelerations of the
        point that starts the segment; with no accelerations, of the spline's
        at ``t_ns``. With the arm's com_offset not zero and no efforts, the
        full model's inverse dynamics of the spline's state at ``t_ns``
        (plant.model_inverse_dynamics): torques that change with the state.
        :meth:`varies` tells whether the torques change within a segment.
        """
        times = self.times_ns
        if self.efforts is not None:
            return self._effort(t_ns, before)
        if t_ns >= times[-1] or t_ns < times[0]:
            return 0.0, 0.0
        i = self.segment(t_ns)
        if arm.com_offset != 0.0:
            position, velocity, acceleration = self.desired(t_ns)
            return model_inverse_dynamics(arm, position, velocity, acceleration)
        if self.accelerations is not None:
            acceleration = self.accelerations[i]
        else:
            acceleration = self.desired(t_ns)[2]
        m1, m2 = nominal_inverse_dynamics(arm, acceleration)
        return float(m1), float(m2)

    def _effort(self, t_ns: int, before: Sequence[float]) -> tuple[float, float]:
        """Return the efforts at ``t_ns`` as JTC samples them (see :meth:`feedforward`)."""
        assert self.efforts is not None
        times = self.times_ns
        if t_ns >= times[-1]:
            e0 = e1 = self.efforts[-1]
            fraction = 0.0
        elif t_ns < times[0]:       # from the switch (at 0) to the first point
            e0, e1 = np.asarray(before, dtype=float), self.efforts[0]
            fraction = max(t_ns, 0) / times[0]
        else:
            i = self.segment(t_ns)
            e0, e1 = self.efforts[i], self.efforts[i + 1]
            fraction = (t_ns - times[i]) / (times[i + 1] - times[i])
        return (float(e0[0] + (e1[0] - e0[0]) * fraction),
                float(e0[1] + (e1[1] - e0[1]) * fraction))

    def varies(self, arm: Arm, t_ns: int, before: Sequence[float] = (0.0, 0.0)) -> bool:
        """
        Tell whether :meth:`feedforward`'s torques change within the segment holding ``t_ns``.

        With efforts: where the efforts of its two points differ (linear in
        time); without: with the arm's com_offset not zero (the state's).
        """
        if self.efforts is None:
            return arm.com_offset != 0.0
        times = self.times_ns
        if t_ns >= times[-1]:
            return False
        if t_ns < times[0]:
            return bool(np.any(np.asarray(before, dtype=float) != self.efforts[0]))
        i = self.segment(t_ns)
        return bool(np.any(self.efforts[i] != self.efforts[i + 1]))


def _spline(a: SplineState, b: SplineState, h: float, t: float, has_velocity: bool,
            has_acceleration: bool) -> SplineState:
    """Return JTC's segment between states a and b (positions, velocities, accelerations)."""
    (p0, v0, a0), (p1, v1, a1) = a, b
    if h <= 0.0:
        return p1, v1, a1
    if not has_velocity:                                    # linear
        slope = (p1 - p0) / h
        return p0 + slope * t, slope, np.zeros(2)
    if not has_acceleration:                                # cubic
        c2 = (-3.0 * p0 + 3.0 * p1 - 2.0 * v0 * h - v1 * h) / h ** 2
        c3 = (2.0 * p0 - 2.0 * p1 + v0 * h + v1 * h) / h ** 3
        return (p0 + v0 * t + c2 * t ** 2 + c3 * t ** 3, v0 + 2.0 * c2 * t + 3.0 * c3 * t ** 2,
                2.0 * c2 + 6.0 * c3 * t)
    # quintic, JTC's coefficients
    c2 = 0.5 * a0
    c3 = (-20.0 * p0 + 20.0 * p1 - 3.0 * a0 * h ** 2 + a1 * h ** 2 - 12.0 * v0 * h
          - 8.0 * v1 * h) / (2.0 * h ** 3)
    c4 = (30.0 * p0 - 30.0 * p1 + 3.0 * a0 * h ** 2 - 2.0 * a1 * h ** 2 + 16.0 * v0 * h
          + 14.0 * v1 * h) / (2.0 * h ** 4)
    c5 = (-12.0 * p0 + 12.0 * p1 - a0 * h ** 2 + a1 * h ** 2 - 6.0 * v0 * h
          - 6.0 * v1 * h) / (2.0 * h ** 5)
    position = p0 + v0 * t + c2 * t ** 2 + c3 * t ** 3 + c4 * t ** 4 + c5 * t ** 5
    velocity = v0 + 2.0 * c2 * t + 3.0 * c3 * t ** 2 + 4.0 * c4 * t ** 3 + 5.0 * c5 * t ** 4
    acceleration = 2.0 * c2 + 6.0 * c3 * t + 12.0 * c4 * t ** 2 + 20.0 * c5 * t ** 3
    return position, velocity, acceleration


def quintic_positions(times: npt.ArrayLike, positions: FloatArray, velocities: FloatArray,
                      accelerations: FloatArray, at: npt.ArrayLike) -> FloatArray:
    """Positions of JTC's quintic spline through points (times s, n x 2 arrays) at ``at`` (s)."""
    times = np.asarray(times, dtype=float)
    result: list[FloatArray] = []
    for t in np.atleast_1d(at):
        i = min(max(int(np.searchsorted(times, t, side='right')) - 1, 0), len(times) - 2)
        h = times[i + 1] - times[i]
        a = (positions[i], velocities[i], accelerations[i])
        b = (positions[i + 1], velocities[i + 1], accelerations[i + 1])
        result.append(_spline(a, b, h, t - times[i], True, True)[0])
    return np.array(result)


@dataclass
class _Running:
    trajectory: ReceivedTrajectory
    start_ns: int
    before: Before          # the state at the switch (JTC's point before the trajectory)
    effort: tuple[float, ...] = (0.0, 0.0)  # the torques commanded then (JTC's effort there)


class SimulatorCore:
    """
    The simulated arm and what it does with trajectories (see the module docstring).

    All states are in the paper's angles; ``convention`` converts statuses.
    """

    def __init__(self, settings: Any) -> None:
        """Start at rest at ``initial_positions``, with the validated simulator settings."""
        self.settings = settings
        self.time_ns = 0
        initial = to_paper(settings.initial_positions, settings.joint2_angle)
        self.state = ArmState(initial)
        self.running: _Running | None = None
        # the trajectory that ran last, once it has ended (what a late one is compared with)
        self.ended: _Running | None = None
        # (trajectory, start, lateness), by start
        self.pending: list[tuple[ReceivedTrajectory, int, float | None]] = []
        self.late_count = 0         # stamped trajectories received after their stamp
        self.paused: str | None = None  # the goal whose trajectory ended with another waiting
        # the last point held by the pd controller after the end
        self.hold: tuple[float, ...] | None = None
        # the last point's efforts, which JTC goes on commanding after the end
        self.hold_effort: tuple[float, float] = (0.0, 0.0)
        self.plant = self._make_plant(settings)

    @staticmethod
    def _make_plant(settings: Any) -> Plant:
        model = PlantModel(settings.arm, com_offset=settings.plant_com_offset,
                           mass_scale=settings.plant_mass_scale,
                           inertia_scale=settings.plant_inertia_scale,
                           viscous_friction=tuple(settings.plant_viscous_friction))
        return Plant(model, step=settings.integration_step,
                     torque_noise=settings.torque_noise,
                     position_noise=settings.position_noise, noise_seed=settings.noise_seed)

    def configure(self, settings: Any) -> None:
        """Take new validated settings (the plant's parameters are read-only)."""
        self.settings = settings

    @property
    def arm(self) -> Arm:
        """Return the arm's parameters (the model the trajectories were planned with)."""
        arm: Arm = self.settings.arm
        return arm

    @property
    def moving(self) -> bool:
        """Tell whether a trajectory runs or waits for its start."""
        return self.running is not None or bool(self.pending)

    @property
    def sample_period_ns(self) -> int:
        """Return the period of the node's steps, 1 / publish_rate (ns): JTC's control loop."""
        return max(1, int(round(NS / self.settings.publish_rate)))

    def first_sample_ns(self, arrival_ns: int) -> int:
        """
        Return the first of the node's steps at or after ``arrival_ns``.

        The node steps from the integration's clock in whole sample periods;
        a trajectory stamped zero starts there, as JTC starts one at the
        first control update that samples it.
        """
        period = self.sample_period_ns
        return self.time_ns + -(-(arrival_ns - self.time_ns) // period) * period

    def arrival_ns(self, owed_ns: float) -> int:
        """
        Return when a trajectory that comes now arrived, in simulated time (ns).

        The node steps the integration in whole sample periods and owes it
        the simulated time since its last step (``owed_ns``): a trajectory
        comes between that step and the next, at most one period after the
        integration's clock. A node that owes more is behind wall time (a
        starved process: its late ticks catch up in bursts, each step
        published as it is taken); the arm's clock that the others see is
        its latest state's, so the trajectory came at its next step, not at
        wall time's instant further on that no one else knows of: there one
        stamped ahead of the published clock (the reach_server's switch
        instant, planned from it) would be counted late and sampled inside a
        segment, and one stamped zero would start later, by all that is
        owed (up to a second), than the reach_server counts its start from.
        """
        return self.time_ns + int(min(owed_ns, float(self.sample_period_ns)))

    @property
    def end_ns(self) -> int | None:
        """Return the instant (ns) the running trajectory ends, or None."""
        run = self.running
        return None if run is None else run.start_ns + run.trajectory.duration_ns

    def _status(self, goal_id: str, state: str, **fields: Any) -> StatusRecord:
        convention = self.settings.joint2_angle
        return StatusRecord(goal_id=goal_id, state=state, stamp_ns=self.time_ns,
                            joint2_angle=convention,
                            position=list(from_paper(self.state.position, convention)),
                            velocity=list(from_paper(self.state.velocity, convention)),
                            late_trajectories=self.late_count, **fields)

    def receive(self, trajectory: ReceivedTrajectory,
                arrival_ns: int | None = None) -> list[StatusRecord]:
        """
        Take a validated trajectory now; return the statuses it causes.

        ``arrival_ns`` is when it arrived in simulated time, if the node
        knows it better than the integration's clock (which advances in
        steps): a stamped trajectory that arrived after its stamp counts as
        late even when the integration has not reached the stamp yet, and
        one stamped zero starts at the first step at or after its arrival.
        """
        stamp = trajectory.stamp_ns
        arrival = self.time_ns if arrival_ns is None else max(int(arrival_ns), self.time_ns)
        lateness: float | None = None
        if stamp:
            lateness = (arrival - stamp) / NS
            if lateness > 0.0:
                self.late_count += 1
        end = stamp + trajectory.duration_ns
        if stamp and end < self.time_ns:
            return [self._status(trajectory.goal_id, 'aborted', lateness=lateness,
                                 reason='its stamp is non-zero and it ends in the past')]
        if not stamp:
            # "now": never before one stamped zero that came earlier and still waits (the
            # node's estimate of now can fall back when a fast motion's owed time is reset)
            stamp_zero = [p[1] for p in self.pending if not p[0].stamp_ns]
            start = max([self.first_sample_ns(arrival), *stamp_zero])
        else:
            start = stamp
        # it replaces whatever would run after its start, waiting ones included; one that
        # waits for the same instant (two trajectories stamped zero within one step) runs
        # first and is replaced there, so that its goal still gets its statuses (a
        # zero-length one is done, anything else preempted)
        self.pending = [p for p in self.pending if p[1] <= start]
        if start > self.time_ns:
            self.pending.append((trajectory, start, lateness))
            return []
        return self._activate(trajectory, start, lateness)

    def _activate(self, trajectory: ReceivedTrajectory, start: int,
                  lateness: float | None = None) -> list[StatusRecord]:
        statuses: list[StatusRecord] = []
        ended = self.running
        if ended is not None and ended.start_ns + ended.trajectory.duration_ns <= self.time_ns:
            # it ends now (a zero-length motion, the arm at its target already) and the
            # integration has not stepped since: it is done, not preempted
            statuses += self._finish()
        before = (tuple(self.state.position), tuple(self.state.velocity))
        first = trajectory.desired(0, before)[0]
        # where the arm was at the trajectory's start: a preempting trajectory that
        # arrives late starts where the running one was then, not where the arm is now;
        # also when that one has ended since (a short plan of a stream, overtaken by the
        # late one's lateness), whose desired state then was its own, or its last point
        was: Values = self.state.position
        run = self.running
        then = run if run is not None else self.ended
        if then is not None and then.start_ns <= start < self.time_ns:
            was = then.trajectory.desired(start - then.start_ns, then.before)[0]
        convention = self.settings.joint2_angle
        distance = max(abs(a - b) for a, b in zip(from_paper(first, convention),
                                                  from_paper(was, convention)))
        tolerance = self.settings.trajectory_start_tolerance
        if distance > tolerance:
            # a trajectory planned for another state (a replayed recording, say)
            # would be executed open loop from here and end elsewhere
            if self.paused == trajectory.goal_id:
                self.paused = None      # its goal ends here: aborted
            why = (f'its start is {distance:.3g} rad from the simulated state '
                   f'(trajectory_start_tolerance {tolerance:g} rad)')
            return statuses + [self._status(trajectory.goal_id, 'aborted', lateness=lateness,
                                            reason=why)]
        # the goal that moves now: the running one's, or the one paused between two of its
        # trajectories
        current = run.trajectory.goal_id if run is not None else self.paused
        continued = current == trajectory.goal_id
        self.paused = None
        if current is not None and not continued:
            statuses.append(self._status(current, 'preempted',
                                         reason=f'replaced by {trajectory.goal_id}'))
        self.running = _Running(trajectory, start, before, tuple(self.state.effort))
        self.hold = None
        self.hold_effort = (0.0, 0.0)
        if not continued:
            statuses.append(self._status(trajectory.goal_id, 'moving', lateness=lateness))
        return statuses

    def _torques(self, at_ns: int | None = None) -> tuple[tuple[float, float], bool]:
        """
        Return the torques to apply now, and whether they change continuously.

        A feed-forward torque that changes within a segment (interpolated
        efforts, the full model's inverse dynamics) is taken at ``at_ns``
        (the middle of the step, for a second-order hold; default now).
        """
        s = self.settings
        position: Values            # the desired state: the trajectory's, or the held point
        velocity: Values
        if self.running is not None:
            run = self.running
            t = self.time_ns - run.start_ns
            trajectory = run.trajectory
            varying = trajectory.varies(self.arm, t, run.effort)
            m1, m2 = trajectory.feedforward(
                self.arm, t if at_ns is None or not varying else at_ns - run.start_ns,
                run.effort)
            if s.controller != 'pd':
                return (m1, m2), varying
            position, velocity, _ = run.trajectory.desired(t, run.before)
        elif self.hold is not None and s.controller == 'pd':
            m1, m2 = self.hold_effort
            position, velocity = self.hold, np.zeros(2)
        else:
            return self.hold_effort, False
        # PD on the joint angles (relative, as encoders measure), as JTC's PID
        q = from_paper(self.state.position, 'relative')
        qd = from_paper(self.state.velocity, 'relative')
        q_d = from_paper(position, 'relative')
        qd_d = from_paper(velocity, 'relative')
        m1 += s.kp[0] * (q_d[0] - q[0]) + s.kd[0] * (qd_d[0] - qd[0])
        m2 += s.kp[1] * (q_d[1] - q[1]) + s.kd[1] * (qd_d[1] - qd[1])
        return clip_torques(self.arm, m1, m2), True

    def _next_event(self, to_ns: int) -> int:
        """Return the next instant where the torques or the trajectory change (<= ``to_ns``)."""
        events = [to_ns]
        if self.pending:
            events.append(self.pending[0][1])
        if self.running is not None:
            run = self.running
            times = run.trajectory.times_ns
            later = bisect_right(times, self.time_ns - run.start_ns)
            if later < len(times):
                events.append(run.start_ns + times[later])
        return max(self.time_ns, min(events))

    def advance(self, to_ns: int) -> list[StatusRecord]:
        """Integrate up to ``to_ns``; return the statuses of what happened on the way."""
        statuses: list[StatusRecord] = []
        step_ns = max(1, int(round(self.settings.integration_step * NS)))
        while self.time_ns < to_ns:
            while self.pending and self.pending[0][1] <= self.time_ns:
                trajectory, start, lateness = self.pending.pop(0)
                statuses += self._activate(trajectory, start, lateness)
            run = self.running
            if run is not None and self.time_ns - run.start_ns >= run.trajectory.duration_ns:
                statuses += self._finish()
                continue
            torques, continuous = self._torques()
            end = self._next_event(to_ns)
            if continuous or not self.plant.exact:
                end = min(end, self.time_ns + step_ns)
            if end <= self.time_ns:
                end = self.time_ns + 1
            run = self.running
            if continuous and run is not None and run.trajectory.varies(
                    self.arm, self.time_ns - run.start_ns, run.effort):
                torques, _ = self._torques((self.time_ns + end) // 2)
            self.plant.advance(self.state, torques[0], torques[1], (end - self.time_ns) / NS)
            self.time_ns = end
        run = self.running
        if run is not None and self.time_ns - run.start_ns >= run.trajectory.duration_ns:
            statuses += self._finish()
        return statuses

    def _finish(self) -> list[StatusRecord]:
        """End the running trajectory; return its 'done' status (none when its goal goes on)."""
        run = self.running
        if run is None:
            return []               # nothing runs: nothing ends
        self.running = None
        self.ended = run
        trajectory = run.trajectory
        last = trajectory.positions[-1]
        self.hold = tuple(last)
        if trajectory.efforts is not None:
            self.hold_effort = (float(trajectory.efforts[-1][0]),
                                float(trajectory.efforts[-1][1]))
        convention = self.settings.joint2_angle
        if self.settings.controller != 'pd':
            self.state.effort = list(self.hold_effort)
        if self.pending and self.pending[0][0].goal_id == trajectory.goal_id:
            # a trajectory of the same goal waits for its start: the motion goes on then
            self.paused = trajectory.goal_id
            return []
        position_error = [abs(a - b) for a, b in zip(from_paper(self.state.position, convention),
                                                     from_paper(last, convention))]
        velocity_error = [abs(v) for v in from_paper(self.state.velocity, convention)]
        return [self._status(trajectory.goal_id, 'done', final_position_error=position_error,
                             final_velocity_error=velocity_error)]

    def measured_position(self) -> FloatArray:
        """Return the positions a sensor reports (with the position noise), paper's angles."""
        return self.plant.measure(self.state)
