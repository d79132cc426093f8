"""
The paper's question for the full model: R_d(M*), where its minimum-switching relay keeps the limits.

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
:class:`full_model.Flow`. The target is in R_d(M*) when the relay exists
(its switching instants in order within [0, T]) and its velocities stay
within both limits; the relay is not in general the full model's minimum
time (:mod:`full_planner` gives that).

:func:`domain_grid` evaluates the verdict on a grid of targets, each
Newton solve started from its neighbour's solution.
"""

import math
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.full_model import Flow, Planner
from twolink_reach_ros.core.full_planner import check_com_offset, FullMotion
from twolink_reach_ros.core.params import ArmParameters
from twolink_reach_ros.core.relay import check_configuration, plan_relay

Pair = Tuple[float, float]


class FullRelay:
    """
    The full model's minimum-switching relay to one target (SI units, the paper's phi).

    ``exists``: Newton's method found it (else ``reason`` says why);
    ``in_domain``: it exists and keeps both velocity limits (the target is in
    R_d(M*)); ``T`` its duration (s); ``switching_times`` and
    ``torque_values`` per drive (as the paper's relay); ``peak_velocity``
    (rad/s) and ``violated`` (link 1, link 2) as :class:`domain.Verdict`;
    ``region``, ``alpha``, ``k`` of the balanced relay it continues;
    ``motion`` its :class:`full_planner.FullMotion` (None if it does not
    exist).
    """

    def __init__(self, exists: bool, reason: str, T: float, switching_times: Dict[str, tuple],
                 torque_values: Dict[str, tuple], peak_velocity: Pair,
                 violated: Tuple[bool, bool], region: str, motion: Optional[FullMotion],
                 unknowns: Optional[List[float]] = None) -> None:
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

    def arcs(self, z: Sequence[float]) -> Tuple[List[int], List[int], List[float], List[tuple]]:
        """The arcs of the unknowns z = (M1's instants, M2's instants, T), sorted."""
        T = z[-1]
        events = [(z[i], 0, i) for i in range(self.count1)]
        events += [(z[self.count1 + i], 1, i) for i in range(self.count2)]
        events.sort()
        codes1, codes2, taus, where = [], [], [], []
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


def _end_and_jacobian(flow: Flow, structure: _Structure, z: List[float], x0: List[float],
                      target: Pair, tol: float) -> Optional[Tuple[np.ndarray, np.ndarray]]:
    """The end conditions E(z) (4) and their Jacobian dE/dz (4 x 4), or None."""
    codes1, codes2, taus, events = structure.arcs(z)
    n = len(taus)
    flow.set_arcs(n, codes1, codes2, [-1] * n, [-1] * n, n)
    if not flow.run(x0, taus, tol, True, False):
        return None
    xs = flow.xs
    E = np.array([xs[4 * n] - target[0], xs[4 * n + 1] - target[1], xs[4 * n + 2],
                  xs[4 * n + 3]])
    jac = flow.jac
    base = 4 * n * n
    D = np.array([[jac[base + 4 * c + r] for c in range(n)] for r in range(4)])   # dx/dtau
    J = np.zeros((4, len(z)))
    for position, (_, joint, index) in enumerate(events):
        column = index if joint == 0 else structure.count1 + index
        J[:, column] = D[:, position] - D[:, position + 1]
    J[:, -1] = D[:, n - 1]
    return E, J


def _newton(flow: Flow, structure: _Structure, z: List[float], x0: List[float],
            target: Pair, iterations: int = 30) -> Tuple[bool, List[float], float]:
    """Newton's method with backtracking on |E|; returns (converged, z, |E|)."""
    scale = 1.0 + abs(target[0] - x0[0]) + abs(target[1] - x0[1])
    result = _end_and_jacobian(flow, structure, z, x0, target, 1e-12)
    if result is None:
        return False, z, math.inf
    E, J = result
    norm = float(np.max(np.abs(E)))
    for _ in range(iterations):
        if norm <= tolerances.FULL_END * scale:
            return True, z, norm
        try:
            step = np.linalg.solve(J, -E)
        except np.linalg.LinAlgError:
            return False, z, norm
        alpha = 1.0
        reach = 0.25 * z[-1] + 0.05
        biggest = float(np.max(np.abs(step)))
        if biggest > reach:
            alpha = reach / biggest
        for _ in range(20):
            trial = [v + alpha * s for v, s in zip(z, step)]
            trial_result = _end_and_jacobian(flow, structure, trial, x0, target, 1e-12)
            if trial_result is not None:
                trial_norm = float(np.max(np.abs(trial_result[0])))
                if trial_norm < norm or trial_norm <= tolerances.FULL_END * scale:
                    z, (E, J), norm = trial, trial_result, trial_norm
                    break
            alpha *= 0.5
        else:
            return False, z, norm
    return norm <= tolerances.FULL_END_ACCEPT * scale, z, norm


def _balanced(arm: ArmParameters, start: Pair, target: Pair, gamma: int):
    """The balanced relay, its structure and its dimensionless unknowns."""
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


def relay_full(arm: ArmParameters, com_offset: float, target: Sequence[float],
               start: Sequence[float] = (0.0, 0.0), gamma: int = 0,
               guess: Optional[List[float]] = None, flow: Optional[Flow] = None) -> FullRelay:
    """
    Return the full model's minimum-switching relay from ``start`` to ``target``, at rest.

    ``gamma`` (0 or 1): the regime of the two-switching torque, as the
    paper's (3.4), (3.7). ``guess``: dimensionless unknowns to start Newton
    from (a neighbour's, :func:`domain_grid`), else the continuation in the
    coupling from the balanced relay. SI units, the paper's absolute angles.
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
    if guess is not None and len(guess) == len(z0):
        flow.k = k
        converged, z, _ = _newton(flow, structure, list(guess), x0, target_)
    if not converged:
        z = list(z0)
        steps = 1 if k == 0.0 else tolerances.FULL_RELAY_STEPS
        for j in range(1, steps + 1):
            flow.k = k * j / steps
            converged, z, _ = _newton(flow, structure, z, x0, target_)
            if not converged:
                break
        flow.k = k
    if not converged:
        return _missing(arm, region, 'Newton found no relay with these switchings', z)
    T = z[-1]
    instants = z[:-1]
    if T <= 0.0 or any(t < -1e-12 * T or t > T * (1.0 + 1e-12) for t in instants):
        return _missing(arm, region, 'the relay\'s switching instants leave [0, T]', z)
    first = instants[:structure.count1]
    second = instants[structure.count1:]
    if first != sorted(first) or second != sorted(second):
        return _missing(arm, region, 'a drive\'s switching instants change their order', z)
    return _verdict(arm, k, structure, z, x0, target_, region)


def _missing(arm: ArmParameters, region: str, reason: str, z: List[float]) -> FullRelay:
    return FullRelay(False, reason, math.nan, {'M1': (), 'M2': ()}, {'M1': (), 'M2': ()},
                     (math.nan, math.nan), (True, True), region, None, z)


def _verdict(arm: ArmParameters, k: float, structure: _Structure, z: List[float],
             x0: List[float], target: Pair, region: str) -> FullRelay:
    """The relay's motion, its peak velocities and the limits it breaks."""
    planner = Planner(arm.J, arm.I2, arm.M, arm.a1, arm.a2, k)
    codes1, codes2, taus, _ = structure.arcs(z)
    planner.set_problem(x0, target, False)
    planner.set_arcs(codes1, codes2, taus, [0.0] * len(taus), [0.0] * len(taus))
    trajectory = planner.trajectory(tolerances.FULL_INTEGRATION)
    if trajectory is None:
        return _missing(arm, region, 'the relay\'s integration failed', z)
    motion = FullMotion(arm, trajectory)
    peak = _peaks(motion)
    limits = (arm.max_velocity1, arm.max_velocity2)
    slack = 1.0 + tolerances.VELOCITY_FULL
    violated = (peak[0] > limits[0] * slack, peak[1] > limits[1] * slack)
    tau, unit = arm.time_scale, arm.max_torque2
    count1 = structure.count1
    times = {'M1': tuple(sorted(t * tau for t in z[:count1])),
             'M2': tuple(sorted(t * tau for t in z[count1:-1]))}
    values = {'M1': tuple(s * arm.M * unit for s in structure.signs1),
              'M2': tuple(s * unit for s in structure.signs2)}
    return FullRelay(True, '', z[-1] * tau, times, values, peak, violated, region, motion, z)


def _peaks(motion: FullMotion) -> Pair:
    """The largest |phi1'|, |phi2'| (rad/s): on the integration's steps, then refined."""
    times = np.linspace(0.0, motion.T, 400)
    _, velocity, _ = motion.sample(times)
    out = []
    for j in range(2):
        i = int(np.argmax(np.abs(velocity[:, j])))
        lo = times[max(i - 1, 0)]
        hi = times[min(i + 1, len(times) - 1)]
        a, b = lo, hi
        golden = 0.6180339887498949
        x1, x2 = b - golden * (b - a), a + golden * (b - a)
        f1 = abs(motion.state(x1)[1][j])
        f2 = abs(motion.state(x2)[1][j])
        for _ in range(60):
            if b - a <= 1e-13 * (1.0 + motion.T):
                break
            if f1 < f2:
                a, x1, f1 = x1, x2, f2
                x2 = a + golden * (b - a)
                f2 = abs(motion.state(x2)[1][j])
            else:
                b, x2, f2 = x2, x1, f1
                x1 = b - golden * (b - a)
                f1 = abs(motion.state(x1)[1][j])
        out.append(max(f1, f2, float(np.max(np.abs(velocity[:, j])))))
    return out[0], out[1]


def domain_grid(arm: ArmParameters, com_offset: float, xs: Sequence[float],
                ys: Sequence[float], start: Sequence[float] = (0.0, 0.0),
                gamma: int = 0) -> Dict[str, np.ndarray]:
    """
    Evaluate R_d(M*) on the grid ``xs`` x ``ys`` of target displacements (rad) from ``start``.

    Returns arrays of shape (len(ys), len(xs)): 'in_domain', 'exists', 'T'
    (s), 'peak1', 'peak2' (rad/s). Rows are swept alternately left and right
    and each Newton solve starts from the previous target's solution when
    their balanced relays share a structure (else from the continuation).
    """
    d = check_com_offset(arm, com_offset)
    start_ = check_configuration('start', start)
    shape = (len(ys), len(xs))
    out = {'in_domain': np.zeros(shape, dtype=bool), 'exists': np.zeros(shape, dtype=bool),
           'T': np.full(shape, math.nan), 'peak1': np.full(shape, math.nan),
           'peak2': np.full(shape, math.nan)}
    flow = Flow(arm.J, arm.I2, arm.M, arm.a1, arm.a2, d / arm.link_length)
    guess: Optional[List[float]] = None
    last_key = None
    for row, y in enumerate(ys):
        columns = range(len(xs)) if row % 2 == 0 else range(len(xs) - 1, -1, -1)
        for column in columns:
            target = (start_[0] + float(xs[column]), start_[1] + float(y))
            relay0, structure, _ = _balanced(arm, start_, target, gamma)
            key = (tuple(structure.signs1), tuple(structure.signs2))
            result = relay_full(arm, d, target, start_, gamma,
                                guess if key == last_key else None, flow)
            if result.exists:
                guess, last_key = result.unknowns, key
            out['in_domain'][row, column] = result.in_domain
            out['exists'][row, column] = result.exists
            out['T'][row, column] = result.T
            out['peak1'][row, column] = result.peak_velocity[0]
            out['peak2'][row, column] = result.peak_velocity[1]
    return out
