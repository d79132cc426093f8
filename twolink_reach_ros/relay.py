"""
Time-optimal relay controls without velocity limits (section 3 of the paper).

In the dimensionless variables (2.6) the equations (2.7) decouple into two
double integrators (ERRATA.md, notation):

    psi = J phi1 + I2 phi2,   psi'' = M1,   |M1| <= M,
    phi2'' = M2 / I2,         |M2| <= 1,

so the minimum time is T = max(2 sqrt(|psi^T| / M), 2 sqrt(I2 |phi2^T|)).
The coordinate with the larger time is *critical*: it moves with one
switching at t0 = T / 2 and the other moves with the two-switching relay of
(3.4) or (3.7). Comparing the two times gives the regions Phi1 (psi
critical), Phi2 (phi2 critical) and Phi0 (both), for any positive
parameters, M <= 1 included (ERRATA.md note 6).

A plan is exact: torques are piecewise constant, so positions are piecewise
quadratic and are integrated in closed form over each segment.
"""

from bisect import bisect_right
import math

#: Relative difference of the two squared times under which a target is on Phi0.
PHI0_TOLERANCE = 1e-12

#: Largest |angle| accepted (rad): far beyond any arm, far below float overflow.
MAX_ANGLE = 1e15


class TargetError(ValueError):
    """A start or target configuration that cannot be planned."""


def check_configuration(name, values):
    """Return ``values`` as a tuple of two finite floats, or raise TargetError."""
    try:
        count = len(values)
    except TypeError:
        raise TargetError(f'{name} must be a pair of angles (rad), got {values!r}') from None
    if count != 2:
        raise TargetError(f'{name} must have 2 angles (rad), got {count}')
    result = []
    for index, value in enumerate(values):
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise TargetError(f'{name}[{index}] is not a number: {value!r}') from None
        if not math.isfinite(number):
            raise TargetError(f'{name}[{index}] must be finite, got {number!r}')
        if abs(number) > MAX_ANGLE:
            raise TargetError(f'{name}[{index}] = {number!r} rad is beyond the '
                              f'{MAX_ANGLE:g} rad this planner accepts')
        result.append(number)
    return result[0], result[1]


class RelayPlan:
    """
    The time-optimal relay motion from ``start`` to ``target`` (both at rest).

    All fields are SI (s, rad, rad/s, rad/s^2, N m):

    - ``region``: 'Phi0', 'Phi1' or 'Phi2'; ``alpha`` and ``k`` its indices
      of (3.2), (3.5), (3.8) (``k`` is None outside Phi0); ``gamma`` the
      regime of the two-switching relay (3.4)/(3.7).
    - ``T``: minimum time.
    - ``switching_times``: ``{'M1': (...), 'M2': (...)}``, seconds from the
      start of the motion; ``torque_values``: ``{'M1': (...), 'M2': (...)}``,
      the torque on each interval between switchings (one more than times).
    - ``times``: the segment boundaries ``0 = t_0 < ... < t_n = T``;
      ``torques``, ``accelerations``: per segment; ``positions``,
      ``velocities``: at each boundary (n + 1 of them).
    """

    __slots__ = ('parameters', 'start', 'target', 'region', 'alpha', 'k', 'gamma', 'T',
                 'switching_times', 'torque_values', 'times', 'torques',
                 'accelerations', 'positions', 'velocities')

    def state(self, t):
        """
        Return (positions, velocities, accelerations) at time ``t`` seconds.

        Before 0 the arm rests at the start, after T at the target.
        """
        times = self.times
        if t < 0.0:
            return self.positions[0], (0.0, 0.0), (0.0, 0.0)
        if t >= self.T:
            return self.positions[-1], (0.0, 0.0), (0.0, 0.0)
        i = bisect_right(times, t) - 1
        dt = t - times[i]
        (p1, p2), (v1, v2), (a1, a2) = (self.positions[i], self.velocities[i],
                                        self.accelerations[i])
        return ((p1 + v1 * dt + 0.5 * a1 * dt * dt, p2 + v2 * dt + 0.5 * a2 * dt * dt),
                (v1 + a1 * dt, v2 + a2 * dt), (a1, a2))

    def segment_index(self, t):
        """Index of the segment that starts at or before ``t`` (clamped)."""
        if not self.torques:
            return 0
        return min(max(bisect_right(self.times, t) - 1, 0), len(self.torques) - 1)

    def peak_velocity(self):
        """
        Max |velocity| of each joint over the motion (rad/s).

        Velocities are piecewise linear, so the maxima are at segment
        boundaries: this evaluates them all (ERRATA.md note 9).
        """
        w1 = w2 = 0.0
        for v1, v2 in self.velocities:
            w1 = max(w1, abs(v1))
            w2 = max(w2, abs(v2))
        return w1, w2


def plan_relay(parameters, start, target, gamma=0):
    """Plan the time-optimal relay motion of section 3 (see RelayPlan)."""
    start = check_configuration('start', start)
    target = check_configuration('target', target)
    if gamma not in (0, 1):
        raise TargetError(f'gamma must be 0 or 1, got {gamma!r}')
    p = parameters
    J, I2, M = p.J, p.I2, p.M
    d1 = target[0] - start[0]                      # phi_i^T of (2.6)
    d2 = target[1] - start[1]
    psi = J * d1 + I2 * d2
    s_psi = abs(psi) / M                           # t0^2 if psi is critical, (3.3)
    s_2 = I2 * abs(d2)                             # t0^2 if phi2 is critical, (3.6)
    sign_psi = 1.0 if psi >= 0.0 else -1.0
    sign_2 = 1.0 if d2 >= 0.0 else -1.0
    g = 1.0 if gamma == 0 else -1.0                # (-1)^gamma

    plan = RelayPlan()
    plan.parameters = p
    plan.start = start
    plan.target = target
    plan.gamma = gamma
    plan.k = None
    scale = max(s_psi, s_2)
    if scale == 0.0:
        # Already at the target: no motion.
        plan.region, plan.alpha, plan.k, plan.T = 'Phi0', 0, 0, 0.0
        plan.switching_times = {'M1': (), 'M2': ()}
        plan.torque_values = {'M1': (0.0,), 'M2': (0.0,)}
        plan.times = (0.0,)
        plan.torques = plan.accelerations = ()
        plan.positions = (start,)
        plan.velocities = ((0.0, 0.0),)
        return plan
    t0 = math.sqrt(scale)
    T = 2.0 * t0
    tau = p.time_scale
    if abs(s_psi - s_2) <= PHI0_TOLERANCE * scale:
        # Phi0 (3.8): both move with one switching at t0 (3.9). k = 0 on the
        # half-line where phi2 and psi have the same sign.
        plan.region = 'Phi0'
        plan.alpha = 0 if psi > 0.0 else 1
        plan.k = 0 if sign_psi == sign_2 else 1
        switch = t0 * tau
        plan.switching_times = {'M1': (switch,), 'M2': (switch,)}
        m1 = sign_psi * M
        m2 = sign_2
        plan.torque_values = {'M1': (m1 * p.max_torque2, -m1 * p.max_torque2),
                              'M2': (m2 * p.max_torque2, -m2 * p.max_torque2)}
        bounds = (0.0, t0, T)
        controls = ((m1, m2), (-m1, -m2))
    elif s_psi > s_2:
        # Phi1 (3.2): psi critical (3.3), phi2 by the relay (3.4).
        plan.region = 'Phi1'
        plan.alpha = 0 if psi > 0.0 else 1
        t1 = g * I2 * d2 / T + 0.5 * t0            # (3.4)
        t2 = t1 + t0
        m1 = sign_psi * M
        plan.switching_times = {'M1': (t0 * tau,), 'M2': (t1 * tau, t2 * tau)}
        plan.torque_values = {'M1': (m1 * p.max_torque2, -m1 * p.max_torque2),
                              'M2': (g * p.max_torque2, -g * p.max_torque2,
                                     g * p.max_torque2)}
        bounds = (0.0, t1, t0, t2, T)
        controls = ((m1, g), (m1, -g), (-m1, -g), (-m1, g))
    else:
        # Phi2 (3.5): phi2 critical (3.6), psi by the relay (3.7).
        plan.region = 'Phi2'
        plan.alpha = 0 if d2 > 0.0 else 1
        t1 = g * psi / (M * T) + 0.5 * t0          # (3.7)
        t2 = t1 + t0
        gm = g * M
        plan.switching_times = {'M1': (t1 * tau, t2 * tau), 'M2': (t0 * tau,)}
        plan.torque_values = {'M1': (gm * p.max_torque2, -gm * p.max_torque2,
                                     gm * p.max_torque2),
                              'M2': (sign_2 * p.max_torque2, -sign_2 * p.max_torque2)}
        bounds = (0.0, t1, t0, t2, T)
        controls = ((gm, sign_2), (-gm, sign_2), (-gm, -sign_2), (gm, -sign_2))
    plan.T = T * tau
    integrate_segments(plan, bounds, controls)
    return plan


def integrate_segments(plan, bounds, controls):
    """
    Fill the segments of ``plan`` by exact integration of (2.7).

    ``bounds`` are dimensionless segment boundaries and ``controls`` the
    dimensionless (M1, M2) on each; zero-length segments are dropped. The
    result is converted to SI and the end set exactly to the target at
    rest. Returns how far the integration itself ended from it (the largest
    of the position errors, rad, and the velocities, rad/s).
    """
    p = plan.parameters
    tau = p.time_scale
    inv_tau2 = 1.0 / (tau * tau)
    inv_J, inv_I2, torque_unit = 1.0 / p.J, 1.0 / p.I2, p.max_torque2
    x1, x2 = plan.start
    v1 = v2 = 0.0
    times = [0.0]
    positions = [plan.start]
    velocities = [(0.0, 0.0)]
    torques = []
    accelerations = []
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
    # The end state is the target at rest; the integration above reaches it
    # up to rounding (the tests check that independently).
    end_error = max(abs(x1 - plan.target[0]), abs(x2 - plan.target[1]),
                    abs(v1 / tau), abs(v2 / tau))
    times[-1] = plan.T
    positions[-1] = plan.target
    velocities[-1] = (0.0, 0.0)
    plan.times = tuple(times)
    plan.torques = tuple(torques)
    plan.accelerations = tuple(accelerations)
    plan.positions = tuple(positions)
    plan.velocities = tuple(velocities)
    return end_error
