"""
R_d(M*): where the full model's minimum-switching relay keeps the velocity limits.

For the balanced arm the paper's relay (3.1)-(3.9) moves the critical
coordinate with one switching and the other with two; R(M*) is where it
keeps both velocity limits. The full model's counterpart (no ROS): the
bang-bang control with the same switchings (each torque switching as few
times as the boundary conditions need: one torque once, the other twice,
with the regime gamma of the torques' signs), whose three switching
instants and duration T solve the four end conditions of the full model,
from rest to the target at rest. :func:`relay_full` finds it by Newton's
method on those four unknowns, continued in the coupling k = d / L from the
balanced relay (the exact solution at k = 0), the sensitivities of
:class:`full_model.Flow`. Near the half-lines Phi0 the coupling can make
the other coordinate critical: where the balanced switchings give no
relay, the other torque switches once instead. The target is in R_d(M*)
when the relay exists (its switching instants in order within [0, T]) and
its velocities stay within both limits; the relay is not in general the full model's minimum
time (:mod:`full_planner` gives that).

:func:`domain_grid` evaluates the verdict on a grid of targets, each
Newton solve started from its neighbour's solution.
"""

import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.full_model import Flow
from twolink_reach_ros.core.full_planner import _planner, check_com_offset, FullMotion
from twolink_reach_ros.core.full_relay import relay_newton
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.relay import check_configuration, plan_relay

Pair = Tuple[float, float]
#: The signs of each drive's torque on its pieces: the relay's switchings.
Signs = Tuple[Tuple[int, ...], Tuple[int, ...]]


class FullRelay:
    """
    The full model's minimum-switching relay to one target (SI units, the paper's phi).

    ``exists``: Newton's method found it (else ``reason`` says why);
    ``in_domain``: it exists and keeps both velocity limits (the target is in
    R_d(M*)); ``T`` its duration (s); ``switching_times`` and
    ``torque_values`` per drive (as the paper's relay); ``peak_velocity``
    (rad/s) and ``violated`` (link 1, link 2) as :class:`domain.Verdict`;
    ``region`` of the balanced relay it continues; ``signs`` the torques'
    signs on each drive's pieces (which torque switches once: on targets
    near Phi0 it may be the other one than in the balanced relay);
    ``motion`` its :class:`full_planner.FullMotion` (None if it does not
    exist).
    """

    def __init__(self, exists: bool, reason: str, T: float,
                 switching_times: Dict[str, Tuple[float, ...]],
                 torque_values: Dict[str, Tuple[float, ...]], peak_velocity: Pair,
                 violated: Tuple[bool, bool], region: str, motion: Optional[FullMotion],
                 unknowns: Optional[List[float]] = None,
                 signs: Optional[Signs] = None) -> None:
        self.exists = exists
        self.reason = reason
        self.T = T
        self.switching_times = switching_times
        self.torque_values = torque_values
        self.peak_velocity = peak_velocity
        self.violated = violated
        self.in_domain = exists and not violated[0] and not violated[1]
        self.region = region
        self.motion = motion
        self.unknowns = unknowns
        self.signs = signs

    def __repr__(self) -> str:
        return (f'FullRelay(exists={self.exists!r}, in_domain={self.in_domain!r}, T={self.T!r}, '
                f'peak_velocity={self.peak_velocity!r})')


class _Structure:
    """The relay's switchings: per drive its signs (alternating) and the unknowns' order."""

    def __init__(self, values1: Sequence[float], values2: Sequence[float]) -> None:
        self.signs1 = [1 if v > 0 else -1 for v in values1]
        self.signs2 = [1 if v > 0 else -1 for v in values2]
        self.count1 = len(values1) - 1          # switchings of each drive
        self.count2 = len(values2) - 1
        self.key: Signs = (tuple(self.signs1), tuple(self.signs2))

    def arcs(self, z: Sequence[float]) -> Tuple[
            List[int], List[int], List[float], List[Tuple[float, int, int]]]:
        """Return the arcs of the unknowns z = (M1's instants, M2's instants, T), sorted."""
        T = z[-1]
        events = [(z[i], 0, i) for i in range(self.count1)]
        events += [(z[self.count1 + i], 1, i) for i in range(self.count2)]
        events.sort()
        codes1: List[int] = []
        codes2: List[int] = []
        taus: List[float] = []
        piece = [0, 0]
        last = 0.0
        for t, joint, _ in events:
            codes1.append(self.signs1[piece[0]])
            codes2.append(self.signs2[piece[1]])
            taus.append(max(t - last, 0.0))
            last = max(t, last)
            piece[joint] += 1
        codes1.append(self.signs1[piece[0]])
        codes2.append(self.signs2[piece[1]])
        taus.append(max(T - last, 0.0))
        return codes1, codes2, taus, events


def _balanced(arm: Arm, start: Pair, target: Pair,
              gamma: int) -> Tuple[Any, _Structure, List[float]]:
    """Return the balanced relay, its structure and its dimensionless unknowns."""
    relay = plan_relay(arm, start, target, gamma)
    tau = arm.time_scale
    times, values = relay.switching_times, relay.torque_values
    v1, v2 = list(values['M1']), list(values['M2'])
    t1, t2 = [t / tau for t in times['M1']], [t / tau for t in times['M2']]
    T = relay.T / tau
    if len(t1) == 1 and len(t2) == 1:           # Phi0: the two-switching form, one at T
        v2 = v2 + [v2[0]]
        t2 = t2 + [T]
    return relay, _Structure(v1, v2), t1 + t2 + [T]


def relay_full(arm: Arm, com_offset: float, target: Sequence[float],
               start: Sequence[float] = (0.0, 0.0), gamma: int = 0,
               guess: Optional[List[float]] = None, flow: Optional[Flow] = None,
               guess_signs: Optional[Signs] = None) -> FullRelay:
    """
    Return the full model's minimum-switching relay from ``start`` to ``target``, at rest.

    ``gamma`` (0 or 1): the regime of the two-switching torque, as the
    paper's (3.4), (3.7). ``guess``: dimensionless unknowns to start Newton
    from (a neighbour's, :func:`domain_grid`; ``guess_signs`` its
    :attr:`FullRelay.signs`), else the continuation in the coupling from the
    balanced relay. Where that finds none and the balanced relay is not on
    Phi0, the relay with the other torque switching once (the other
    coordinate critical), from both switching at T/2. SI units, the paper's
    absolute angles.
    """
    d = check_com_offset(arm, com_offset)
    start_ = check_configuration('start', start)
    target_ = check_configuration('target', target)
    relay, structure, z0 = _balanced(arm, start_, target_, gamma)
    region = relay.region
    if relay.T == 0.0:
        return FullRelay(True, '', 0.0, {'M1': (), 'M2': ()}, {'M1': (0.0,), 'M2': (0.0,)},
                         (0.0, 0.0), (False, False), region, None, [])
    k = d / arm.link_length
    if flow is None:
        flow = Flow(arm.J, arm.I2, arm.M, arm.a1, arm.a2, k)
    x0 = [start_[0], start_[1], 0.0, 0.0]
    converged = False
    z = list(z0)
    if guess is not None and len(guess) == len(z0) and guess_signs in (None, structure.key):
        flow.k = k
        converged, z, _ = _newton(flow, structure, list(guess), x0, target_)
    if not converged:
        converged, z = _continuation(flow, structure, z0, x0, target_, k)
    result = _checked(arm, k, structure, converged, z, x0, target_, region)
    if result.exists or region == 'Phi0':
        return result
    # Near the half-lines Phi0 the coupling can make the other coordinate critical: the
    # relay whose other torque switches once, from the two switching at T/2 (Phi0's form)
    other = _other(arm, start_, target_, region)
    T = z0[-1]
    if guess is not None and len(guess) == 4 and guess_signs == other.key:
        attempts = [list(guess)]
    else:
        attempts = []
    attempts += [[f * T / 2.0, f * T / 2.0, f * T, f * T] for f in (1.0, 1.2, 0.8)]
    flow.k = k
    for start_z in attempts:
        converged, z, _ = _newton(flow, other, start_z, x0, target_)
        if converged:
            second = _checked(arm, k, other, converged, z, x0, target_, region)
            if second.exists:
                return second
    return result


def _other(arm: Arm, start: Pair, target: Pair, region: str) -> _Structure:
    """Return the switchings of the other critical coordinate than the balanced ``region``'s."""
    psi = arm.J * (target[0] - start[0]) + arm.I2 * (target[1] - start[1])   # (2.6)
    s1 = 1 if psi > 0.0 else -1
    s2 = 1 if target[1] - start[1] > 0.0 else -1
    if region == 'Phi2':          # phi2 critical there: here psi, M1 switching once
        return _Structure([s1, -s1], [s2, -s2, s2])
    return _Structure([s1, -s1, s1], [s2, -s2])


def _checked(arm: Arm, k: float, structure: _Structure, converged: bool, z: List[float],
             x0: List[float], target: Pair, region: str) -> FullRelay:
    """Return the verdict of Newton's answer z on ``structure``, or why it is no relay."""
    if not converged:
        return _missing(arm, region, 'Newton found no relay with these switchings', z,
                        structure)
    T = z[-1]
    instants = z[:-1]
    if T <= 0.0 or any(t < -1e-12 * T or t > T * (1.0 + 1e-12) for t in instants):
        return _missing(arm, region, "the relay's switching instants leave [0, T]", z,
                        structure)
    first = instants[:structure.count1]
    second = instants[structure.count1:]
    if first != sorted(first) or second != sorted(second):
        return _missing(arm, region, "a drive's switching instants change their order", z,
                        structure)
    return _verdict(arm, k, structure, z, x0, target, region)


def _newton(flow: Flow, structure: _Structure, z: List[float], x0: List[float],
            target: Pair) -> Tuple[bool, List[float], float]:
    """Run the kernel's Newton method on the relay's instants and T (relay_newton)."""
    converged, z, norm = relay_newton(flow, structure.signs1, structure.signs2, z, x0, target,
                                      30, tolerances.FULL_END, tolerances.FULL_END_ACCEPT)
    return bool(converged), list(z), float(norm)


def _continuation(flow: Flow, structure: _Structure, z0: List[float], x0: List[float],
                  target: Pair, k: float) -> Tuple[bool, List[float]]:
    """Newton's method continued in the coupling from 0 to k, halving a step that fails."""
    z = list(z0)
    done = 0.0
    step = k / tolerances.FULL_RELAY_STEPS if k != 0.0 else 0.0
    failures = 0
    while True:
        nxt = k if (step == 0.0 or abs(done + step) >= abs(k)) else done + step
        flow.k = nxt
        converged, trial, _ = _newton(flow, structure, z, x0, target)
        if converged:
            z = trial
            done = nxt
            if done == k:
                return True, z
            step *= 1.5
        else:
            failures += 1
            if failures > tolerances.FULL_STEP_FAILURES or step == 0.0:
                flow.k = k
                return False, z
            step *= 0.5
    return False, z


def _missing(arm: Arm, region: str, reason: str, z: List[float],
             structure: Optional[_Structure] = None) -> FullRelay:
    return FullRelay(False, reason, math.nan, {'M1': (), 'M2': ()}, {'M1': (), 'M2': ()},
                     (math.nan, math.nan), (True, True), region, None, z,
                     structure.key if structure is not None else None)


def _verdict(arm: Arm, k: float, structure: _Structure, z: List[float],
             x0: List[float], target: Pair, region: str) -> FullRelay:
    """Return the relay's verdict: its motion, peak velocities and the limits it breaks."""
    planner = _planner(arm, k)
    codes1, codes2, taus, _ = structure.arcs(z)
    planner.set_problem(x0, target, False)
    planner.set_arcs(codes1, codes2, taus, [0.0] * len(taus), [0.0] * len(taus))
    trajectory = planner.trajectory(tolerances.FULL_INTEGRATION)
    if trajectory is None:
        return _missing(arm, region, "the relay's integration failed", z)
    motion = FullMotion(arm, trajectory)
    raw = trajectory.peaks()
    peak = (raw[0] / arm.time_scale, raw[1] / arm.time_scale)
    limits = (arm.max_velocity1, arm.max_velocity2)
    slack = 1.0 + tolerances.VELOCITY_FULL
    violated = (peak[0] > limits[0] * slack, peak[1] > limits[1] * slack)
    tau, unit = arm.time_scale, arm.max_torque2
    count1 = structure.count1
    times = {'M1': tuple(sorted(t * tau for t in z[:count1])),
             'M2': tuple(sorted(t * tau for t in z[count1:-1]))}
    values = {'M1': tuple(s * arm.M * unit for s in structure.signs1),
              'M2': tuple(s * unit for s in structure.signs2)}
    return FullRelay(True, '', z[-1] * tau, times, values, peak, violated, region, motion, z,
                     structure.key)


def domain_grid(arm: Arm, com_offset: float, xs: Sequence[float],
                ys: Sequence[float], start: Sequence[float] = (0.0, 0.0),
                gamma: int = 0) -> Dict[str, np.ndarray]:
    """
    Evaluate R_d(M*) on the grid ``xs`` x ``ys`` of target displacements (rad) from ``start``.

    Returns arrays of shape (len(ys), len(xs)): 'in_domain', 'exists', 'T'
    (s), 'peak1', 'peak2' (rad/s). Rows are swept alternately left and right
    and each Newton solve starts from the previous target's relay when it
    has the same switchings (else from the continuation).
    """
    d = check_com_offset(arm, com_offset)
    start_ = check_configuration('start', start)
    shape = (len(ys), len(xs))
    out = {'in_domain': np.zeros(shape, dtype=bool), 'exists': np.zeros(shape, dtype=bool),
           'T': np.full(shape, math.nan), 'peak1': np.full(shape, math.nan),
           'peak2': np.full(shape, math.nan)}
    flow = Flow(arm.J, arm.I2, arm.M, arm.a1, arm.a2, d / arm.link_length)
    guess: Optional[List[float]] = None
    last_key: Optional[Signs] = None
    for row, y in enumerate(ys):
        columns = range(len(xs)) if row % 2 == 0 else range(len(xs) - 1, -1, -1)
        for column in columns:
            target = (start_[0] + float(xs[column]), start_[1] + float(y))
            result = relay_full(arm, d, target, start_, gamma, guess, flow, last_key)
            if result.exists:
                guess, last_key = result.unknowns, result.signs
            out['in_domain'][row, column] = result.in_domain
            out['exists'][row, column] = result.exists
            out['T'][row, column] = result.T
            out['peak1'][row, column] = result.peak_velocity[0]
            out['peak2'][row, column] = result.peak_velocity[1]
    return out
