"""
Minimum-time plans of the full model (link 2's centre of mass off joint 2), from any state.

The equations and the solver are the compiled kernels' (:mod:`full_model`
names the modules). This module is the public side: it checks the problem
(com_offset d with I2 - m2 d^2 > 0, finite angles, a start velocity within
the limits), converts it to the dimensionless variables (2.6) (the coupling
k = d / L), builds the candidate arc sequences from the balanced planner's
exact plan of the same problem (its segments coded: a torque at its bound,
a velocity held at its limit, else a free torque), solves each
(:meth:`full_structure.Planner.solve`: SQP on the arc durations, the
maximum principle's check, changes of the sequence), keeps the fastest
feasible one and integrates it once more with error control for the
motion. Where no candidate is certified optimal, a coarse direct
transcription (CasADi and IPOPT, imported for this fallback only) gives
one more sequence. A problem with no feasible motion found is refused with
the reason (:class:`FullModelError`); a refusal never yields a motion.

Public functions take and return SI units and the paper's absolute angles
(phi2, not q2), as the other core planners.
"""

from bisect import bisect_right
import math
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from twolink_reach_ros.core import params, tolerances
# (the paper's model's plans, which the candidates start from, whatever the arm's com_offset)
from twolink_reach_ros.core.balanced_planner import plan_balanced as plan_goal
from twolink_reach_ros.core.full_model import accelerations
from twolink_reach_ros.core.full_structure import Planner
from twolink_reach_ros.core.full_trajectory import Trajectory
from twolink_reach_ros.core.motion import Ends
from twolink_reach_ros.core.moving_start import check_start_velocity, plan_stop
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.relay import check_configuration, TargetError

Pair = Tuple[float, float]

#: One arc: (code of M1, code of M2, duration, M1 if free, M2 if free), dimensionless (2.6).
Arc = List[float]

#: Per drive ('M1', 'M2'): switching instants (s), or the torques between them (N m).
Switchings = Dict[str, Tuple[Any, ...]]


class FullModelError(TargetError):
    """A problem the full-model planner refuses (a bad com_offset, no motion found), with why."""


def check_com_offset(arm: Arm, com_offset: float) -> float:
    """Return com_offset d [m] as a float, or raise FullModelError: finite, I2 - m2 d^2 > 0."""
    try:
        return params.check_com_offset(com_offset, arm.inertia2, arm.link2_mass)
    except params.ParameterError as error:
        raise FullModelError(str(error)) from None


# ---------------------------------------------------------------------------------------
# The motion


class FullMotion(Ends):
    """
    A motion of the full model, from its start (t = 0) to T, at rest at T (SI units).

    The interface of :class:`motion.Motion` where it applies: ``times`` the
    arc boundaries 0 = t_0 < ... < t_n = T (s); ``torques`` per arc (M1, M2)
    [N m], None for a torque that holds a velocity at its limit (it varies
    with the state); ``positions``, ``velocities`` at each boundary; ``T``,
    ``start``, ``start_velocity``, ``end``; :meth:`state` and :meth:`sample`
    (positions, velocities and accelerations, from the dense output of the
    integration with error control: accurate to about 1e-10 rad),
    :meth:`efforts`, :meth:`peak_velocity`, :meth:`after`, :meth:`segments`,
    :meth:`switching`; and :meth:`torques_at`, the joint torques at t.
    ``codes`` per arc: each joint's law (+-1 its bound, 0 a constant torque,
    +-2 its velocity held at +-its limit; M2's +-3: link 1's velocity held at
    +-its limit by M2, M1 at its bound).
    """

    def __init__(self, arm: Arm, trajectory: Trajectory, offset: float = 0.0) -> None:
        self._arm = arm
        self._trajectory = trajectory
        self._offset = offset                   # (dimensionless; after(t) shifts it)
        tau = arm.time_scale
        unit = arm.max_torque2
        starts = list(trajectory.starts) + [trajectory.T]
        first = bisect_right(starts, offset) - 1 if offset > 0.0 else 0
        first = min(max(first, 0), max(trajectory.n - 1, 0))
        bounds = [offset] + [t for t in starts[first + 1:] if t > offset]
        if len(bounds) == 1:
            bounds.append(max(offset, trajectory.T))
        self.times = tuple((t - offset) * tau for t in bounds)
        codes = []
        torques = []
        for i in range(first, first + len(bounds) - 1):
            c1, c2 = trajectory.codes1[i], trajectory.codes2[i]
            codes.append((c1, c2))
            torques.append((None if c1 in (2, -2) else trajectory.m1[i] * unit,
                            None if c2 in (2, -2, 3, -3) else trajectory.m2[i] * unit))
        self.codes = tuple(codes)
        self.torques = tuple(torques)
        ends = [self._raw(t) for t in bounds]
        self.positions = tuple((e[0], e[1]) for e in ends)
        self.velocities = tuple((e[2] / tau, e[3] / tau) for e in ends)

    def _raw(self, t: float) -> Tuple[float, ...]:
        """Return the eight numbers of Trajectory.at at dimensionless t (clamped)."""
        trajectory = self._trajectory
        return trajectory.at(min(max(t, 0.0), trajectory.T))

    @property
    def time_scale(self) -> float:
        """The arm's time scale sqrt(m2 L^2 / M2^0) (s, (2.6)): the pace of its dynamics."""
        return self._arm.time_scale

    def state(self, t: float) -> Tuple[Pair, Pair, Pair]:
        """
        Return (positions, velocities, accelerations) at ``t`` seconds.

        Before 0: the start with its velocity and no acceleration; at or after
        T: the end at rest.
        """
        if t < 0.0:
            return self.positions[0], self.velocities[0], (0.0, 0.0)
        if t >= self.T:
            return self.positions[-1], (0.0, 0.0), (0.0, 0.0)
        tau = self._arm.time_scale
        r = self._raw(self._offset + t / tau)
        return ((r[0], r[1]), (r[2] / tau, r[3] / tau),
                (r[4] / (tau * tau), r[5] / (tau * tau)))

    def sample(self, times: Any) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at ``times`` (s), as three (n x 2) arrays."""
        times = np.asarray(times, dtype=float).ravel()
        tau = self._arm.time_scale
        inside = (times >= 0.0) & (times < self.T)
        raw = np.array(self._trajectory.sample(
            list(self._offset + times[inside] / tau))).reshape(-1, 8)
        positions = np.empty((times.size, 2))
        velocities = np.zeros((times.size, 2))
        accelerations = np.zeros((times.size, 2))
        positions[times < 0.0] = self.positions[0]
        velocities[times < 0.0] = self.velocities[0]
        positions[times >= self.T] = self.positions[-1]
        positions[inside] = raw[:, 0:2]
        velocities[inside] = raw[:, 2:4] / tau
        accelerations[inside] = raw[:, 4:6] / (tau * tau)
        return positions, velocities, accelerations

    def torques_at(self, t: float) -> Pair:
        """Return the joint torques (M1, M2) [N m] at ``t`` s (zero outside [0, T))."""
        if t < 0.0 or t >= self.T:
            return 0.0, 0.0
        unit = self._arm.max_torque2
        r = self._raw(self._offset + t / self._arm.time_scale)
        return r[6] * unit, r[7] * unit

    def efforts(self, times: Any) -> np.ndarray:
        """Return the torques (N m) at ``times`` (zero outside [0, T)), an (n x 2) array."""
        times = np.asarray(times, dtype=float).ravel()
        out = np.zeros((times.size, 2))
        inside = (times >= 0.0) & (times < self.T)
        if np.any(inside):
            raw = np.array(self._trajectory.sample(
                list(self._offset + times[inside] / self._arm.time_scale))).reshape(-1, 8)
            out[inside] = raw[:, 6:8] * self._arm.max_torque2
        return out

    def peak_velocity(self) -> Pair:
        """Max |velocity| of each joint over the motion (rad/s), on the integration's steps."""
        trajectory = self._trajectory
        lo = self._offset
        points = [lo] + [t for t in trajectory.step_t if t > lo]
        points += [0.5 * (a + b) for a, b in zip(points, points[1:] + [trajectory.T])]
        points.append(trajectory.T)
        raw = np.array(trajectory.sample([min(t, trajectory.T) for t in points])).reshape(-1, 8)
        tau = self._arm.time_scale
        return (float(np.max(np.abs(raw[:, 2]))) / tau, float(np.max(np.abs(raw[:, 3]))) / tau)

    def after(self, t: float) -> 'FullMotion':
        """Return the rest of the motion from ``t`` s on, as a motion starting at 0."""
        if t <= 0.0:
            return self
        tau = self._arm.time_scale
        return FullMotion(self._arm, self._trajectory,
                          min(self._offset + t / tau, self._trajectory.T))

    def arcs_after(self, t: float) -> List[Arc]:
        """
        Return the arcs of the motion from ``t`` s on, as the search takes them (dimensionless).

        The arc that holds t is cut there; the others are whole. A plan from
        the state at t to a nearby target starts its search from them
        (:func:`plan_full`'s ``warm``).
        """
        trajectory = self._trajectory
        cut = self._offset + max(t, 0.0) / self._arm.time_scale
        starts = list(trajectory.starts) + [trajectory.T]
        arcs: List[Arc] = []
        for i in range(trajectory.n):
            begin, end = max(starts[i], cut), starts[i + 1]
            if end - begin <= 1e-13 * (1.0 + end):
                continue
            c1, c2 = int(trajectory.codes1[i]), int(trajectory.codes2[i])
            arcs.append([c1, c2, end - begin, trajectory.m1[i] if c1 == 0 else 0.0,
                         trajectory.m2[i] if c2 == 0 else 0.0])
        return arcs

    def segments(self) -> List[List[Optional[float]]]:
        """Return the arcs as ``[[t_start, M1, M2], ...]`` (s, N m; None: a torque that holds)."""
        return [[t, m1, m2] for t, (m1, m2) in zip(self.times, self.torques)]

    def switching(self, scale: Pair = (1.0, 1.0)) -> Tuple[Switchings, Switchings]:
        """
        Return (switching_times, torque_values) per drive, as :meth:`motion.Motion.switching`.

        A drive switches where its law changes (another bound, or holding a
        velocity); its value on a piece that holds a velocity is None.
        """
        times: Dict[str, List[float]] = {'M1': [], 'M2': []}
        values: Dict[str, List[Optional[float]]] = {'M1': [], 'M2': []}
        for key, j in (('M1', 0), ('M2', 1)):
            last = None
            for i, (codes, torque) in enumerate(zip(self.codes, self.torques)):
                law = (codes[j], torque[j])
                if last is not None and law[0] == last[0] and (
                        law[1] is None or last[1] is None
                        or abs(law[1] - last[1]) <= tolerances.SWITCH * scale[j]):
                    continue
                if last is not None:
                    times[key].append(self.times[i])
                values[key].append(torque[j])
                last = law
        return ({k: tuple(v) for k, v in times.items()},
                {k: tuple(v) for k, v in values.items()})


# ---------------------------------------------------------------------------------------
# The plan


class FullPlan:
    """
    A minimum-time plan of the full model (SI units, the paper's phi).

    ``motion`` (:class:`FullMotion`); ``T`` its duration (s); ``start``,
    ``start_velocity``, ``target`` (for a stop: where the arm comes to rest)
    and ``com_offset`` the problem; ``kind`` 'full_model' or 'full_stop';
    ``certified``: the maximum principle holds at the solution (no needle
    variation lowers T by more than tolerances.FULL_NEEDLE per unit of its
    length), i.e. the motion is an extremal of the minimum-time problem (a
    local optimum; a global one is not proved); ``balanced_T`` the balanced
    plan's minimum time of the same problem (s); ``end_error`` the largest
    deviation of the integrated end state from the target at rest (rad,
    rad/s); ``switching_times`` and ``torque_values`` per drive;
    ``stats``: how the plan was found (candidates, SQP iterations,
    integrations, the time it took).
    """

    def __init__(self, arm: Arm, com_offset: float, start: Pair, start_velocity: Pair,
                 target: Pair, motion: FullMotion, certified: bool, balanced_T: float,
                 end_error: float, kind: str, stats: Dict[str, Any]) -> None:
        self.parameters = arm
        self.com_offset = com_offset
        self.start = start
        self.start_velocity = start_velocity
        self.target = target
        self.motion = motion
        self.T = motion.T
        self.certified = certified
        self.balanced_T = balanced_T
        self.end_error = end_error
        self.kind = kind
        self.stats = stats
        switching = motion.switching((arm.max_torque1, arm.max_torque2))
        self.switching_times, self.torque_values = switching

    @property
    def switching_count(self) -> int:
        return len(self.switching_times['M1']) + len(self.switching_times['M2'])

    def torques(self, t: float) -> Pair:
        """Return (M1, M2) [N m], the joint torques at an instant (s from the start)."""
        return self.motion.torques_at(t)

    def state(self, t: float) -> Tuple[Pair, Pair, Pair]:
        """Return (positions, velocities, accelerations) at ``t`` s."""
        return self.motion.state(t)

    def __repr__(self) -> str:
        return (f'FullPlan(kind={self.kind!r}, start={self.start}, target={self.target}, '
                f'T={self.T!r}, certified={self.certified!r})')


# ---------------------------------------------------------------------------------------
# Candidate sequences from the balanced plan


def segments_of(arm: Arm, motion: Any) -> List[Arc]:
    """
    Return the arcs of a balanced plan's motion, each joint coded (full_model's codes).

    A torque at its bound is a bang (+-1); else a velocity at its limit at both
    ends of the segment is held (+-2); else the torque is free (0, its value).
    """
    tau = arm.time_scale
    unit = arm.max_torque2
    arcs: List[Arc] = []
    for i, (m1, m2) in enumerate(motion.torques):
        h = (motion.times[i + 1] - motion.times[i]) / tau
        if h <= 0.0:
            continue
        va, vb = motion.velocities[i], motion.velocities[i + 1]
        codes = []
        values = []
        for m, bound, limit, j in ((m1, arm.max_torque1, arm.max_velocity1, 0),
                                   (m2, arm.max_torque2, arm.max_velocity2, 1)):
            if abs(abs(m) - bound) <= 1e-9 * bound:
                codes.append(1 if m > 0 else -1)
                values.append(0.0)
            elif (abs(abs(va[j]) - limit) <= 1e-9 * limit
                  and abs(va[j] - vb[j]) <= 1e-9 * limit):
                codes.append(2 if va[j] > 0 else -2)
                values.append(0.0)
            else:
                codes.append(0)
                values.append(m / unit)
        arc = [codes[0], codes[1], h, values[0], values[1]]
        if arcs and arcs[-1][:2] == arc[:2] and 0 not in arc[:2]:
            arcs[-1][2] += h
        else:
            arcs.append(arc)
    return arcs


def _cut(arcs: List[Arc], t: float) -> List[Arc]:
    """Split the arc that holds time t (from the start) at t; return the new list."""
    out: List[Arc] = []
    start = 0.0
    for arc in arcs:
        end = start + arc[2]
        if start < t < end and min(t - start, end - t) > 1e-13 * (1.0 + end):
            first = list(arc)
            first[2] = t - start
            second = list(arc)
            second[2] = end - t
            out += [first, second]
        else:
            out.append(list(arc))
        start = end
    return out


def _bang_bang(arcs: List[Arc], joint: int, bound: float, sign: float,
               moment: bool) -> List[Arc]:
    """
    Replace each run of free torques of ``joint`` by bangs with its impulse (and moment).

    With ``moment`` (the run must also leave the same displacement): + - +
    times ``sign`` with two switchings where they exist, else - + -; without
    (a stop: only the velocity counts) one switching. A run that cannot be
    matched keeps its free torques.
    """
    out = [list(a) for a in arcs]
    index = 0
    while index < len(out):
        if out[index][joint] != 0:
            index += 1
            continue
        begin = index
        while index < len(out) and out[index][joint] == 0:
            index += 1
        t0 = sum(a[2] for a in out[:begin])
        h = sum(a[2] for a in out[begin:index])
        t1 = t0 + h
        impulse = 0.0
        first_moment = 0.0
        start = t0
        for a in out[begin:index]:
            end = start + a[2]
            u = a[3 + joint]
            impulse += u * a[2]
            first_moment += u * ((t1 - start) ** 2 - (t1 - end) ** 2) / 2.0
            start = end
        switches = _switches(h, impulse, first_moment, bound, sign, moment)
        if switches is None:
            switches = _switches(h, impulse, first_moment, bound, -sign, moment)
            if switches is None:
                continue
        signs, times = switches
        cut = list(out)
        for t in times:
            cut = _cut(cut, t0 + t)
        # set the codes of the run's pieces
        rebuilt: List[Arc] = []
        start = 0.0
        for a in cut:
            end = start + a[2]
            middle = 0.5 * (start + end) - t0
            if t0 - 1e-15 <= 0.5 * (start + end) <= t1 + 1e-15 and a[joint] == 0:
                piece = sum(1 for t in times if t < middle)
                a = list(a)
                a[joint] = int(signs[piece])
                a[3 + joint] = 0.0
            rebuilt.append(a)
            start = end
        out = rebuilt
        index = 0
    merged: List[Arc] = []
    for a in out:
        if merged and merged[-1][:2] == a[:2] and 0 not in a[:2]:
            merged[-1][2] += a[2]
        else:
            merged.append(a)
    return merged


def _switches(h: float, impulse: float, moment: float, bound: float, sign: float,
              with_moment: bool) -> Optional[Tuple[Tuple[float, ...], List[float]]]:
    """Return the switching times (from the run's start) of a bang-bang run, or None."""
    if h <= 0.0:
        return None
    s = sign * bound
    if not with_moment:
        ta = 0.5 * (h + impulse / s)
        if -1e-12 * h <= ta <= h * (1.0 + 1e-12):
            return (sign, -sign), [min(max(ta, 0.0), h)]
        return None
    w = 0.5 * (h - impulse / s)                   # the middle, opposite piece
    if not -1e-12 * h <= w <= h * (1.0 + 1e-12):
        return None
    w = min(max(w, 0.0), h)
    if w <= 1e-14 * h:
        return (sign,), []
    a = (0.5 * h * h + w * w - moment / s) / (2.0 * w)   # t1 - ta
    b = a - w                                             # t1 - tb
    if not (-1e-12 * h <= b and a <= h * (1.0 + 1e-12)):
        return None
    ta = min(max(h - a, 0.0), h)
    tb = min(max(h - b, 0.0), h)
    return (sign, -sign, sign), [ta, tb]


def _candidates(arm: Arm, start: Pair, velocity: Pair, target: Pair,
                stop: bool) -> Tuple[List[List[Arc]], List[List[Arc]], Any]:
    """
    Return the candidate sequences from the balanced plans, and the first plan's motion.

    First the balanced plans' arcs as they are (from rest both regimes gamma of
    the two-switching relay), their free torques free; then the same with each
    run of free torques replaced by bangs with its impulse and moment
    (:func:`_bang_bang`), each drive's first bang of either sign: four
    candidates per plan, fewer where they coincide. (The full model's
    extremals from one start are often several, and which sign each drive
    leads with decides among them: up to 8 % of T on the benchmark's arms.)
    """
    if stop:
        motions = [plan_stop(arm, start, velocity).motion]
    elif velocity[0] == 0.0 and velocity[1] == 0.0:
        motions = [plan_goal(arm, start, target, gamma).motion for gamma in (0, 1)]
    else:
        motions = [plan_goal(arm, start, target, 0, start_velocity=velocity).motion]
    free: List[List[Arc]] = []
    bangs: List[List[Arc]] = []
    for motion in motions:
        arcs = segments_of(arm, motion)
        if not arcs:
            continue
        if arcs not in free:
            free.append(arcs)
        if any(a[0] == 0 or a[1] == 0 for a in arcs):
            for sign1, sign2 in ((1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)):
                bang = _bang_bang(_bang_bang(arcs, 0, arm.M, sign1, not stop), 1, 1.0, sign2,
                                  not stop)
                if bang not in bangs and bang not in free:
                    bangs.append(bang)
    return free, bangs, motions[0]


# ---------------------------------------------------------------------------------------
# The fallback: a coarse direct transcription, for its sequence of arcs

#: The transcriptions built (a CasADi solver per arm, coupling and kind of problem).
_TRANSCRIPTIONS: Dict[Tuple[float, ...], Any] = {}


def _transcription(arm: Arm, k: float, stop: bool, count: int) -> Any:
    """
    Return IPOPT on a coarse direct transcription of the problem, built once per arm, k, grid.

    Dimensionless (2.6): the unknowns T, the states at the nodes and the
    torques, constant on each of ``count`` intervals of length T / count;
    one step of the classical Runge-Kutta method per interval on the
    equations of :mod:`full_model` (written here in CasADi's symbols); the
    velocity limits at the nodes. Its parameters: the start (4) and the
    target (2). CasADi is imported here only: the planner needs it for this
    fallback alone.
    """
    key = (arm.J, arm.I2, arm.M, arm.a1, arm.a2, k, float(stop), float(count))
    solver = _TRANSCRIPTIONS.get(key)
    if solver is not None:
        return solver
    import casadi as ca                         # (lazily: the fallback's only)
    J, I2 = arm.J, arm.I2
    x = ca.SX.sym('x', 4)
    u = ca.SX.sym('u', 2)
    ks = k * ca.sin(x[1] - x[0])
    kc = k * ca.cos(x[1] - x[0])
    r1 = u[0] - u[1] + ks * x[3] * x[3]         # (2.1) with the coupling: H a = Q - h
    r2 = u[1] - ks * x[2] * x[2]
    acc1 = (r1 - kc * r2 / I2) / (J - kc * kc / I2)
    rate = ca.Function('rate', [x, u], [ca.vertcat(x[2], x[3], acc1, (r2 - kc * acc1) / I2)])
    horizon = ca.SX.sym('T')
    states = ca.SX.sym('X', 4, count + 1)
    torques = ca.SX.sym('U', 2, count)
    given = ca.SX.sym('p', 6)
    h = horizon / count
    gaps = [states[:, 0] - given[0:4]]
    for i in range(count):
        y, v = states[:, i], torques[:, i]
        k1 = rate(y, v)
        k2 = rate(y + 0.5 * h * k1, v)
        k3 = rate(y + 0.5 * h * k2, v)
        k4 = rate(y + h * k3, v)
        gaps.append(states[:, i + 1] - y - h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
    gaps.append(states[2:4, count])
    if not stop:
        gaps.append(states[0:2, count] - given[4:6])
    problem = {'x': ca.vertcat(horizon, ca.vec(states), ca.vec(torques)), 'f': horizon,
               'g': ca.vertcat(*gaps), 'p': given}
    options: Dict[str, Any] = {'print_level': 0, 'sb': 'yes', 'tol': 1e-8,
                               'max_iter': tolerances.FULL_FALLBACK_ITERATIONS}
    solver = ca.nlpsol('full_fallback', 'ipopt', problem, {'print_time': False,
                                                           'ipopt': options})
    if len(_TRANSCRIPTIONS) > 8:
        _TRANSCRIPTIONS.clear()
    _TRANSCRIPTIONS[key] = solver
    return solver


def _transcribed_arcs(arm: Arm, k: float, x0: List[float], target: Pair, stop: bool,
                      guess: Any, count: int) -> Tuple[List[Tuple[str, List[Arc]]], str]:
    """
    Return the sequences read off the coarse transcription's optimum, named, and IPOPT's status.

    Started from ``guess`` (the balanced plan's motion), and where IPOPT
    fails from there, from a straight line to the end over half as long
    again, at rest throughout with no torques. Two readings, the search
    tries both (each is the better one on some problems: T up to 5e-4
    apart): in the first, on each interval a torque at its bound is a bang,
    else it is free at the interval's value; neighbours of equal codes (and
    free torques within 0.1 of each other; 0.3, then 1, where the arcs would
    exceed the planner's capacity) are one arc, and velocities on their
    limits are left to the search (an arc that holds one where the solution
    touches it). The second (:func:`_read_holds`) also reads holds and
    switchings off the grid.
    """
    tau = arm.time_scale
    M, a1, a2 = arm.M, arm.a1, arm.a2
    horizon = max(guess.T / tau, 1e-3)
    times = np.linspace(0.0, guess.T, count + 1)
    positions, velocities, _ = guess.sample(times)
    y = np.vstack([positions.T, velocities.T * tau])
    y[2] = np.clip(y[2], -a1, a1)
    y[3] = np.clip(y[3], -a2, a2)
    middles = 0.5 * (times[1:] + times[:-1])
    m = guess.efforts(middles).T / np.array([[arm.max_torque2], [arm.max_torque2]])
    m[0] = np.clip(m[0], -M, M)
    m[1] = np.clip(m[1], -1.0, 1.0)
    inf = math.inf
    lower = np.concatenate(([1e-6], np.tile([-inf, -inf, -a1, -a2], count + 1),
                            np.tile([-M, -1.0], count)))
    upper = np.concatenate(([inf], np.tile([inf, inf, a1, a2], count + 1),
                            np.tile([M, 1.0], count)))
    line = np.zeros((4, count + 1))
    for j in range(2):
        line[j] = np.linspace(x0[j], positions[-1, j], count + 1)
    initials = [np.concatenate(([horizon], y.ravel(order='F'), m.ravel(order='F'))),
                np.concatenate(([1.5 * horizon], line.ravel(order='F'), np.zeros(2 * count)))]
    solver = _transcription(arm, k, stop, count)
    for initial in initials:
        solution = solver(x0=np.clip(initial, lower, upper), lbx=lower, ubx=upper, lbg=0.0,
                          ubg=0.0, p=list(x0) + [target[0], target[1]])
        status = str(solver.stats()['return_status'])
        if solver.stats()['success']:
            break
    else:
        return [], status
    z = np.asarray(solution['x'], dtype=float).ravel()
    h = z[0] / count
    controls = z[1 + 4 * (count + 1):].reshape(count, 2)
    nodes = z[1:1 + 4 * (count + 1)].reshape(count + 1, 4)
    readings: List[Tuple[str, List[Arc]]] = []
    for name, arcs in (('', _read_free(arm, h, controls)),
                       (' holds', _read_holds(arm, k, h, nodes, controls))):
        if arcs is not None and all(arcs != read for _, read in readings):
            readings.append((name, arcs))
    if not readings:
        return [], 'too many arcs'
    return readings, status


def _capacity(arcs: List[Arc]) -> bool:
    """Whether a sequence fits the planner's capacity (90 variables), with room."""
    return len(arcs) + sum(1 for a in arcs for c in a[:2] if c == 0) <= 80


def _read_free(arm: Arm, h: float, controls: np.ndarray) -> Optional[List[Arc]]:
    """Return the first reading of :func:`_transcribed_arcs` (None: beyond the capacity)."""
    M = arm.M
    count = len(controls)
    on = tolerances.FULL_FALLBACK_ON_BOUND
    for near in (0.1, 0.3, 1.0):               # (coarser where the arcs exceed the capacity)
        arcs: List[Arc] = []
        for i in range(count):
            u1, u2 = controls[i]
            c1 = int(np.sign(u1)) if abs(u1) >= M * (1.0 - on) else 0
            c2 = int(np.sign(u2)) if abs(u2) >= 1.0 - on else 0
            arc = [c1, c2, h, float(u1) if c1 == 0 else 0.0, float(u2) if c2 == 0 else 0.0]
            last = arcs[-1] if arcs else None
            if last is not None and last[:2] == arc[:2] and all(
                    abs(last[3 + j] - arc[3 + j]) <= near for j in range(2)):
                width = last[2] + h
                last[3] = (last[3] * last[2] + arc[3] * h) / width
                last[4] = (last[4] * last[2] + arc[4] * h) / width
                last[2] = width
            else:
                arcs.append(arc)
        if _capacity(arcs):
            return arcs
    return None


def _holding_m2(arm: Arm, k: float, node: np.ndarray, m1: float) -> float:
    """Return the M2 that holds link 1's velocity (phi1'' = 0) at ``node``, M1 = m1 (2.6)."""
    # (phi1'' is affine in M2, Q = (M1 - M2, M2): its root from two of the model's solves)
    at = [accelerations(arm.J, arm.I2, k, node[0], node[1], node[2], node[3], m1 - m2, m2)[0]
          for m2 in (0.0, 1.0)]
    slope = at[1] - at[0]
    return -at[0] / slope if slope != 0.0 else math.inf


def _read_holds(arm: Arm, k: float, h: float, nodes: np.ndarray,
                controls: np.ndarray) -> Optional[List[Arc]]:
    """
    Return the second reading of :func:`_transcribed_arcs`: holds and switchings read too.

    An interval whose velocity of a joint is on its limit at both its nodes
    (within FULL_FALLBACK_ON_BOUND) holds it (+-2); where that is link 1 with
    M1 at its bound, M2 holds it (+-3) unless link 2 is held too, if the
    torque that holds it is within M2's bound at one node at least (else M2
    is read as on the other intervals: where I2 + k c nears 0, M2 has no
    hold on link 1). A free torque between opposite bangs is a switching
    inside its interval, where the two bangs give its mean. Neighbours of
    equal codes are one arc (free torques within 0.1 of each other). None
    where the arcs exceed the capacity.
    """
    M, a1, a2 = arm.M, arm.a1, arm.a2
    on = tolerances.FULL_FALLBACK_ON_BOUND
    count = len(controls)
    codes = []
    for i in range(count):
        c = [0, 0]
        for j, limit, bound in ((0, a1, M), (1, a2, 1.0)):
            va, vb = nodes[i, 2 + j], nodes[i + 1, 2 + j]
            if min(abs(va), abs(vb)) >= limit * (1.0 - on) and va * vb > 0.0:
                c[j] = 2 if va > 0.0 else -2
            elif abs(controls[i, j]) >= bound * (1.0 - on):
                c[j] = 1 if controls[i, j] > 0.0 else -1
        if abs(c[0]) == 2 and abs(controls[i, 0]) >= M * (1.0 - on) and abs(c[1]) != 2:
            c[0] = 1 if controls[i, 0] > 0.0 else -1
            if min(abs(_holding_m2(arm, k, nodes[e], c[0] * M)) for e in (i, i + 1)) <= 1.0:
                c[1] = 3 if nodes[i, 2] > 0.0 else -3
        codes.append(c)
    pieces: List[Arc] = []
    for i in range(count):
        c = codes[i]
        parts = [[c[0], c[1], h, float(controls[i, 0]) if c[0] == 0 else 0.0,
                  float(controls[i, 1]) if c[1] == 0 else 0.0]]
        for j, bound in ((0, M), (1, 1.0)):
            if c[j] != 0 or i == 0 or i == count - 1:
                continue
            before, after = codes[i - 1][j], codes[i + 1][j]
            if abs(before) != 1 or after != -before:
                continue
            share = min(max(0.5 * (1.0 + controls[i, j] / (before * bound)), 0.0), 1.0)
            split: List[Arc] = []
            for a in parts:
                first, second = list(a), list(a)
                first[2], second[2] = a[2] * share, a[2] * (1.0 - share)
                first[j], second[j] = before, after
                first[3 + j] = second[3 + j] = 0.0
                split += [piece for piece in (first, second) if piece[2] > 0.0]
            parts = split
        pieces += parts
    arcs: List[Arc] = []
    for a in pieces:
        last = arcs[-1] if arcs else None
        if last is not None and last[:2] == a[:2] and (0 not in a[:2] or all(
                abs(last[3 + j] - a[3 + j]) <= 0.1 for j in range(2))):
            width = last[2] + a[2]
            last[3] = (last[3] * last[2] + a[3] * a[2]) / width
            last[4] = (last[4] * last[2] + a[4] * a[2]) / width
            last[2] = width
        else:
            arcs.append(list(a))
    return arcs if _capacity(arcs) else None


def _held_chains(arm: Arm, k: float, trajectory: Trajectory,
                 band: float = tolerances.FULL_CHAIN_BANDS[0]) -> List[List[Arc]]:
    """
    Return sequences of a motion with its free torques that ride a velocity limit held.

    Free torques constant on each arc (a coarse grid's, a balanced
    candidate's) follow a velocity limit only as a chain of arcs, each
    touching the limit inside and leaving it a little at its ends: the
    exact solution of that sequence is slower than the hold it stands for.
    An arc with a free torque whose link velocity stays within ``band``
    (relative) of its limit at five points holds it instead: the free
    torque's own link (+-2), or link 1 by M2 with M1 at its bound (+-3,
    where a torque within M2's bound holds it at one of those points, as in
    :func:`_read_holds`). One sequence per chain (changed arcs at most one
    apart), each with that chain held alone, then all of them held; arcs of
    equal codes are one. [] where no arc changes.
    """
    limits = (arm.a1, arm.a2)
    bounds = list(trajectory.starts) + [trajectory.T]
    read: List[Tuple[int, int]] = []
    for i in range(trajectory.n):
        c1, c2 = trajectory.codes1[i], trajectory.codes2[i]
        t0, h = bounds[i], bounds[i + 1] - bounds[i]
        points = [np.array(trajectory.at(t0 + f * h)[:4]) for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
        on = [0, 0]
        for j in range(2):
            speeds = [point[2 + j] for point in points]
            if all(abs(v) >= limits[j] * (1.0 - band) for v in speeds) and (
                    min(speeds) > 0.0 or max(speeds) < 0.0):
                on[j] = 1 if speeds[0] > 0.0 else -1
        n1, n2 = c1, c2
        if c1 == 0 and on[0]:
            n1 = 2 * on[0]
        if c2 == 0 and on[1]:
            n2 = 2 * on[1]
        elif c2 == 0 and on[0] and abs(c1) == 1 and min(
                abs(_holding_m2(arm, k, point, c1 * arm.M)) for point in points) <= 1.0:
            n2 = 3 * on[0]
        read.append((n1, n2))
    changed = [i for i in range(trajectory.n)
               if read[i] != (trajectory.codes1[i], trajectory.codes2[i])]
    chains: List[List[int]] = []
    for i in changed:
        if chains and i <= chains[-1][-1] + 2:      # (one unchanged arc between: one chain)
            chains[-1].append(i)
        else:
            chains.append([i])
    out: List[List[Arc]] = []
    for chosen in [set(c) for c in chains] + ([set(changed)] if len(chains) > 1 else []):
        arcs: List[Arc] = []
        for i in range(trajectory.n):
            n1, n2 = read[i] if i in chosen else (trajectory.codes1[i], trajectory.codes2[i])
            h = bounds[i + 1] - bounds[i]
            arc = [n1, n2, h, trajectory.m1[i] if n1 == 0 else 0.0,
                   trajectory.m2[i] if n2 == 0 else 0.0]
            last = arcs[-1] if arcs else None
            if last is not None and last[:2] == arc[:2] and 0 not in arc[:2]:
                last[2] += h
            elif h > 0.0:
                arcs.append(arc)
        if _capacity(arcs):
            out.append(arcs)
    return out


#: The planners kept per arm (their workspaces are large: a new one costs a few ms, more than
#: many a plan). The coupling is not part of the key: each problem sets its own.
_PLANNERS: Dict[Tuple[float, ...], Planner] = {}


def _planner(arm: Arm, k: float) -> Planner:
    """Return the arm's planner, at coupling ``k``."""
    key = (arm.J, arm.I2, arm.M, arm.a1, arm.a2)
    planner = _PLANNERS.get(key)
    if planner is None:
        if len(_PLANNERS) > 8:
            _PLANNERS.clear()
        planner = _PLANNERS[key] = Planner(arm.J, arm.I2, arm.M, arm.a1, arm.a2, k)
        planner.stall = tolerances.FULL_STALL_ROUNDS
        planner.near_tol = tolerances.FULL_VISITED_NEAR
    planner.set_coupling(k)
    return planner


class _Search:
    """The solves of one problem: the best feasible motion found, and what was tried."""

    def __init__(self, planner: Planner, x0: List[float], target: Pair, stop: bool) -> None:
        self.planner = planner
        self.x0 = x0
        self.target = target
        self.stop = stop
        self.best: Optional[Tuple[int, float, Any, Trajectory, float]] = None
        self.tried: List[Tuple[str, int, float]] = []
        planner.visited = []

    def load(self, arcs: Sequence[Sequence[float]]) -> None:
        planner = self.planner
        planner.set_problem(self.x0, self.target, self.stop)
        planner.set_arcs([int(a[0]) for a in arcs], [int(a[1]) for a in arcs],
                         [float(a[2]) for a in arcs], [float(a[3]) for a in arcs],
                         [float(a[4]) for a in arcs])

    def solve(self, rounds: int) -> int:
        """
        Solve from the loaded sequence; 0 certified, 1 feasible, 3 nothing feasible.

        The search integrates at tolerances.FULL_SEARCH_INTEGRATION; its
        solution is polished at FULL_INTEGRATION (a few SQP iterations on the
        same sequence) before its final integration. 5: the search came upon
        a solution on the way of an earlier certified one (:meth:`Planner.solve`),
        so it would end there too: not polished, nothing new.
        """
        planner = self.planner
        planner.final_tol = tolerances.FULL_SEARCH_INTEGRATION
        planner.trail = []
        status = planner.solve(rounds, tolerances.FULL_END, tolerances.FULL_NEEDLE)
        planner.final_tol = tolerances.FULL_INTEGRATION
        planner.curvature = True
        if status == 5:
            return 5
        trail = list(planner.trail)
        if status > 1:
            return 3
        if planner.sqp(tolerances.FULL_POLISH, tolerances.FULL_END) > 1:
            return 3
        planner.cleanup_public()                # (no arcs of zero length in the motion)
        trajectory = planner.trajectory(tolerances.FULL_INTEGRATION)
        if (trajectory is None or planner.end_error > tolerances.FULL_END_ACCEPT
                or planner.violation > tolerances.VELOCITY_FULL):
            # near a motion but not on it (the SQP stopped short): the constraints alone,
            # from there (Newton's steps of least norm; T is then not the least)
            if status == 0:
                return 3
            planner.objective = False
            restored = planner.sqp(tolerances.FULL_POLISH, tolerances.FULL_END)
            planner.objective = True
            if restored > 1:
                return 3
            planner.cleanup_public()
            trajectory = planner.trajectory(tolerances.FULL_INTEGRATION)
            if (trajectory is None or planner.end_error > tolerances.FULL_END_ACCEPT
                    or planner.violation > tolerances.VELOCITY_FULL):
                return 3
        best = self.best
        # the faster motion (certified or not: an extremal is not the global optimum), the
        # certified one of two within FULL_SAME of each other
        if (best is None or planner.T < best[1] * (1.0 - tolerances.FULL_SAME)
                or (status < best[0] and planner.T <= best[1] * (1.0 + tolerances.FULL_SAME))):
            self.best = (status, planner.T, planner.arcs(), trajectory, planner.end_error)
        if status == 0:
            planner.visited.extend(trail)
        return status

    def certified(self) -> bool:
        """Return whether the best motion found is certified by the maximum principle."""
        return self.best is not None and self.best[0] == 0

    def attempt(self, name: str, arcs: Sequence[Sequence[float]], rounds: int,
                curvature: bool = True) -> int:
        """Solve from ``arcs``; ``curvature``: the SQP starts from the differences' Hessian."""
        self.load(arcs)
        self.planner.curvature = curvature
        try:
            status = self.solve(rounds)
        except ValueError:                      # (beyond the planner's capacity: 60 arcs)
            status = 3
            self.planner.final_tol = tolerances.FULL_INTEGRATION
        self.planner.curvature = True
        self.tried.append((name, status, self.planner.T if status <= 1 or status == 5
                           else math.nan))
        return status

    def continuation(self, arcs: Sequence[Sequence[float]], k: float, steps: int) -> int:
        """
        Follow the solution from the balanced plan's arcs as the coupling grows to k.

        At each step the sequence solved at the last coupling starts the next
        (its changes, needles and holds, on the way); a step that fails is
        halved. Returns the status at k.
        """
        planner = self.planner
        current = [list(a) for a in arcs]
        done = 0.0
        step = k / steps
        failures = 0
        status = 3
        while abs(done) < abs(k):
            nxt = done + step if abs(done + step) < abs(k) else k
            planner.set_coupling(nxt)
            self.load(current)
            planner.final_tol = tolerances.FULL_SEARCH_INTEGRATION
            try:
                status = planner.solve(tolerances.FULL_STEP_ROUNDS, tolerances.FULL_END,
                                       tolerances.FULL_NEEDLE)
            except ValueError:                  # (beyond the planner's capacity)
                status = 3
            planner.final_tol = tolerances.FULL_INTEGRATION
            if status <= 1:
                planner.trajectory(tolerances.FULL_INTEGRATION)
                if (planner.end_error > tolerances.FULL_END_ACCEPT
                        or planner.violation > tolerances.VELOCITY_FULL):
                    status = 3
            if status > 1:
                failures += 1
                if failures > tolerances.FULL_STEP_FAILURES:
                    break
                step *= 0.5
                continue
            current = [list(a) for a in planner.arcs()]
            done = nxt
        planner.set_coupling(k)
        if abs(done) < abs(k):
            self.tried.append(('continuation', 3, math.nan))
            return 3
        self.load(current)
        status = self.solve(tolerances.FULL_ROUNDS)
        self.tried.append(('continuation', status, planner.T if status <= 1 else math.nan))
        return status


def _solve(arm: Arm, d: float, start: Pair, velocity: Pair, target: Pair,
           stop: bool, kind: str, warm: Optional[Sequence[Sequence[float]]] = None) -> FullPlan:
    """
    Plan the full model's minimum-time motion; refuse if no feasible one is found.

    With ``warm`` (the arcs of a running plan from the start on) its
    sequence first: where that gives a motion it is the answer, certified
    or not (the running motion continued: a streamed target's plan must be
    on time). Else the search: every candidate from the balanced plans with
    its free torques as bangs (the fastest kept); where none is certified by
    the maximum principle, those with their free torques free, then the
    sequences read off a coarse direct transcription
    (:func:`_transcribed_arcs`; on the finer grid too where none of them is
    certified), and only if none of them gives a motion the continuation in
    the coupling from the balanced plan (k from 0 up to d / L). The fastest
    feasible motion is kept (certified ones first).
    """
    clock = time.perf_counter()
    tau = arm.time_scale
    k = d / arm.link_length
    x0 = [start[0], start[1], velocity[0] * tau, velocity[1] * tau]
    planner = _planner(arm, k)
    planner.set_coupling(k)
    planner.iterations = 0
    planner.passes = 0
    free, bangs, balanced = _candidates(arm, start, velocity, target, stop)
    balanced_T = balanced.T
    search = _Search(planner, x0, target, stop)
    continued = warm is not None and len(warm) > 0 and search.attempt(
        'running plan', warm, tolerances.FULL_ROUNDS, False) <= 1
    if continued:
        bangs, free = [], []            # (the running plan continued: on time, if not certified)
    # every bang-bang candidate (where the balanced plan has free torques): their searches
    # are mostly short, and each may end on another extremal, the fastest kept; then, only
    # where none is certified, those free torques free (their search can creep for
    # hundreds of iterations)
    for index, arcs in enumerate(bangs):
        search.attempt(f'bang-bang {index}', arcs, tolerances.FULL_ROUNDS, False)
    if not search.certified():
        for index, arcs in enumerate(free):
            search.attempt(f'balanced {index}', arcs, tolerances.FULL_ROUNDS, False)
            if search.certified():
                break
    certified = search.certified()
    if not certified and not continued and k != 0.0:
        # no candidate certified: the sequence of a coarse transcription's optimum
        # (nearer the optimum than the continuation from the balanced plan finds, at a
        # fraction of its cost)
        for count in tolerances.FULL_FALLBACK_INTERVALS:    # (a finer grid if need be)
            try:
                readings, why = _transcribed_arcs(arm, k, x0, target, stop, balanced, count)
            except ImportError:                 # (casadi, of requirements.txt, not installed)
                readings, why = [], 'casadi is not installed'
            status = 3
            if not readings:
                search.tried.append((f'transcription {count} ({why})', 3, math.nan))
            for name, read in readings:
                status = min(status, search.attempt(f'transcription {count}{name}', read,
                                                    tolerances.FULL_ROUNDS))
            # (a certified motion, or no grid will give one: done; else the finer grid, whose
            # sequences are nearer the optimum: up to 5e-3 of T on the paper's arm)
            if status == 0 or 'Infeasible' in why or 'casadi' in why:
                break
    for _ in range(tolerances.FULL_CHAIN_PASSES):
        # (the best motion found rides a velocity limit with a chain of free torques: held;
        # again from a faster one found so)
        best = search.best
        if best is None or best[0] == 0 or continued or k == 0.0:
            break
        # (the narrower band first; the wider only where that gave no faster motion)
        tried: List[List[Arc]] = []
        for band in tolerances.FULL_CHAIN_BANDS:
            for held in _held_chains(arm, k, best[3], band):
                if held not in tried:
                    search.attempt(f'held chains {len(tried)}', held, tolerances.FULL_ROUNDS)
                    tried.append(held)
            if search.best is not best:
                break
        if search.best is best:
            break
    if search.best is None and free and k != 0.0:
        search.continuation(free[0], k, tolerances.FULL_STEPS)
    stats = {'tried': search.tried, 'iterations': planner.iterations,
             'integrations': planner.passes, 'seconds': time.perf_counter() - clock}
    if search.best is None:
        raise FullModelError(
            f'the full-model planner found no motion within the limits from {tuple(start)} '
            f'(velocity {tuple(velocity)} rad/s) to '
            f'{"rest" if stop else tuple(target)} with com_offset {d!r} m '
            f'(tried: {", ".join(name for name, _, _ in search.tried)})'
            + ('; a direct transcription finds the problem infeasible: from this state no '
               'motion may stay within the velocity limits' if any(
                   'Infeasible' in name for name, _, _ in search.tried) else ''))
    status, _, arcs, trajectory, end_error = search.best
    motion = FullMotion(arm, trajectory)
    if stop:
        target = motion.end
    return FullPlan(arm, d, start, velocity, target, motion, status == 0, balanced_T,
                    end_error, kind, stats)


def plan_full(arm: Arm, com_offset: float, target: Sequence[float],
              start: Sequence[float] = (0.0, 0.0),
              start_velocity: Sequence[float] = (0.0, 0.0),
              warm: Optional[Sequence[Sequence[float]]] = None) -> FullPlan:
    """
    Plan the minimum-time motion of the full model to ``target`` (rad) at rest.

    From ``start`` (rad) moving at ``start_velocity`` (rad/s, within the
    limits (2.5)); the paper's absolute angles, SI units. ``warm``: the arcs
    of a running plan from its state at the start on
    (:meth:`FullMotion.arcs_after`), for a target near that plan's (a
    streamed target): its sequence is solved first, and where it is
    certified the search ends there. Raises :class:`FullModelError` (a
    TargetError) with the reason when it refuses.
    """
    d = check_com_offset(arm, com_offset)
    start_ = check_configuration('start', start)
    target_ = check_configuration('target', target)
    velocity = check_start_velocity(arm, start_velocity)
    return _solve(arm, d, start_, velocity, target_, False, 'full_model', warm)


def stop_full(arm: Arm, com_offset: float, start: Sequence[float],
              start_velocity: Sequence[float]) -> FullPlan:
    """Plan the minimum-time stop of the full model, to rest anywhere (SI, the paper's phi)."""
    d = check_com_offset(arm, com_offset)
    start_ = check_configuration('start', start)
    velocity = check_start_velocity(arm, start_velocity)
    return _solve(arm, d, start_, velocity, start_, True, 'full_stop')
