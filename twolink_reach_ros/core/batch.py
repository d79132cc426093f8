"""
Many goals at once: the verdict and the minimum time T_v, vectorised (pure: no ROS).

What the command line's ``plan --batch`` computes for every row, with numpy
instead of one Python call per target:

- :func:`relay_batch`: the paper's relay plan of section 3 for arrays of
  starts and targets at rest, with its verdict (is the target in R(M*)?).
  It repeats :func:`relay.plan_relay` and :func:`motion.integrate`
  operation by operation, so every number (switching times, torques,
  segment boundaries, peak velocities, hence the verdict itself) is the
  single-target path's to the last bit; the tests compare them.
- :func:`velocity_limited_times`: T_v, the minimum time under the torque and
  the velocity limits (:mod:`velocity_limited`), for arrays of targets. The
  face bounds of the reachable set of half displacements are integrals of
  fixed piecewise-linear velocity profiles, inverted in closed form; a
  target on a face (the bound is attained by a known admissible motion or a
  convex combination of two) has T_v = twice the bound. A target in the arc
  sector is solved by a vectorised Newton's method on the closed-form
  integrals of the one-parameter family of paths. The few rows where that
  does not converge are handed to :func:`velocity_limited.plan_velocity_limited`.
  The tests compare T_v with that per-target planner (another
  implementation of the construction) within 1e-9 relative.

Inside R(M*) the relay keeps the velocity limits and nothing is faster than
T*, so T_v = T exactly there and nothing else is computed.

Angles in rad, times in s and velocities in rad/s at this module's boundary.
"""

from dataclasses import dataclass
from functools import lru_cache
import math

import numpy as np

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.relay import region_codes
from twolink_reach_ros.core.velocity_limited import _top_profiles, plan_velocity_limited

#: Codes of ``BatchPlan.critical``: what limits the time of each row.
CRITICAL_NAMES = ('relay', 'psi', 'phi2', 'phi1', 'arc', 'planner')
RELAY, PSI, PHI2, PHI1, ARC, PLANNER = range(6)


# ---------------------------------------------------------------------------
# The relay of section 3, vectorised and bit-identical to relay.plan_relay.

@dataclass
class RelayBatch:
    """
    Relay plans and verdicts of n targets at rest: every field is a numpy array.

    ``region`` (0 Phi0, 1 Phi1, 2 Phi2, as relay.REGION_NAMES), ``alpha``,
    ``k`` (-1 outside Phi0), ``T`` (s), ``peak_velocity1``,
    ``peak_velocity2`` (rad/s), ``violated1``, ``violated2``, ``reachable``
    (bool); and for :meth:`plan_fields` the dimensionless switching times
    ``t0``, ``t1``, ``t2``, the duration ``T_dimensionless`` and the torque
    signs ``m1`` (sign(psi) M) and ``sign2`` (sign(phi2)).
    """

    parameters: object
    gamma: int
    region: np.ndarray
    alpha: np.ndarray
    k: np.ndarray
    T: np.ndarray
    peak_velocity1: np.ndarray
    peak_velocity2: np.ndarray
    violated1: np.ndarray
    violated2: np.ndarray
    reachable: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    t2: np.ndarray
    T_dimensionless: np.ndarray
    m1: np.ndarray
    sign2: np.ndarray

    def plan_fields(self, i):
        """
        Return (switching_times, torques, segments) of row ``i`` as the record has them.

        ``switching_times`` and ``torques`` as RelayPlan's (lists, s and N m),
        ``segments`` as Motion.segments() of the relay; the arithmetic is
        plan_relay's and integrate's.
        """
        p = self.parameters
        tau, unit = p.time_scale, p.max_torque2
        region = self.region[i]
        t0, T = float(self.t0[i]), float(self.T_dimensionless[i])
        if T == 0.0:
            return {'M1': [], 'M2': []}, {'M1': [0.0], 'M2': [0.0]}, []
        g = 1.0 if self.gamma == 0 else -1.0
        m1, s2 = float(self.m1[i]), float(self.sign2[i])
        if region == 0:
            switching = {'M1': [t0 * tau], 'M2': [t0 * tau]}
            values = {'M1': [m1 * unit, -m1 * unit], 'M2': [s2 * unit, -s2 * unit]}
            bounds = (0.0, t0, T)
            controls = ((m1, s2), (-m1, -s2))
        else:
            t1, t2 = float(self.t1[i]), float(self.t2[i])
            bounds = (0.0, t1, t0, t2, T)
            if region == 1:
                switching = {'M1': [t0 * tau], 'M2': [t1 * tau, t2 * tau]}
                values = {'M1': [m1 * unit, -m1 * unit], 'M2': [g * unit, -g * unit, g * unit]}
                controls = ((m1, g), (m1, -g), (-m1, -g), (-m1, g))
            else:
                gm = g * p.M
                switching = {'M1': [t1 * tau, t2 * tau], 'M2': [t0 * tau]}
                values = {'M1': [gm * unit, -gm * unit, gm * unit], 'M2': [s2 * unit, -s2 * unit]}
                controls = ((gm, s2), (-gm, s2), (-gm, -s2), (gm, -s2))
        segments = []
        start = 0.0
        for j, (c1, c2) in enumerate(controls):
            if bounds[j + 1] - bounds[j] <= 0.0:
                continue                            # integrate drops empty segments
            segments.append([start, c1 * unit, c2 * unit])
            start = bounds[j + 1] * tau
        return switching, values, segments


def relay_batch(parameters, start1, start2, target1, target2, gamma=0):
    """
    Plan the relay of section 3 for arrays (rad, finite, at rest); see RelayBatch.

    The arithmetic is that of relay.plan_relay and motion.integrate, in the
    same order, so the results equal theirs exactly.
    """
    p = parameters
    I2, M = p.I2, p.M
    d1 = np.asarray(target1, dtype=float) - np.asarray(start1, dtype=float)
    d2 = np.asarray(target2, dtype=float) - np.asarray(start2, dtype=float)
    psi = p.J * d1 + p.I2 * d2                             # relay.decoupled_squares
    s_psi = np.abs(psi) / p.M
    s_2 = p.I2 * np.abs(d2)
    sign_psi = np.where(psi >= 0.0, 1.0, -1.0)
    sign_2 = np.where(d2 >= 0.0, 1.0, -1.0)
    g = 1.0 if gamma == 0 else -1.0
    scale = np.maximum(s_psi, s_2)
    rest = scale == 0.0
    t0 = np.sqrt(scale)
    T = 2.0 * t0
    region = region_codes(s_psi, s_2)
    phi0, phi1, phi2 = region == 0, region == 1, region == 2
    with np.errstate(divide='ignore', invalid='ignore'):
        t1 = np.where(phi1, g * I2 * d2 / T + 0.5 * t0,           # (3.4)
                      g * psi / (M * T) + 0.5 * t0)               # (3.7)
    t2 = t1 + t0
    alpha = np.where(phi2, d2 <= 0.0, psi <= 0.0).astype(np.int8)
    alpha[rest] = 0
    k = np.where(phi0, sign_psi != sign_2, -1).astype(np.int8)
    k[rest] = 0
    m1 = sign_psi * M
    gm = g * M
    # motion.integrate on the boundaries 0, t1, t0, t2, T (on Phi0: 0, t0, t0, T, T)
    bounds = (np.zeros_like(t0), np.where(phi0, t0, t1), t0, np.where(phi0, T, t2), T)
    tau = p.time_scale
    inv_J, inv_I2 = 1.0 / p.J, 1.0 / p.I2
    v1 = np.zeros_like(t0)
    v2 = np.zeros_like(t0)
    w1 = np.zeros_like(t0)
    w2 = np.zeros_like(t0)
    lengths = [bounds[i + 1] - bounds[i] for i in range(4)]
    kept = [h > 0.0 for h in lengths]
    later = [kept[1] | kept[2] | kept[3], kept[2] | kept[3], kept[3], None]
    for i, (early, alternating) in enumerate(((1.0, 1.0), (1.0, -1.0), (-1.0, -1.0),
                                              (-1.0, 1.0))):
        c1 = np.where(phi2, gm * alternating, m1 * early)
        c2 = np.where(phi1, g * alternating, sign_2 * early)
        h = lengths[i]
        v1 = np.where(kept[i], v1 + (c1 - c2) * inv_J * h, v1)
        v2 = np.where(kept[i], v2 + c2 * inv_I2 * h, v2)
        if i < 3:
            # the velocity after the last segment is set to rest exactly
            counts = kept[i] & later[i]
            w1 = np.where(counts, np.maximum(w1, np.abs(v1 / tau)), w1)
            w2 = np.where(counts, np.maximum(w2, np.abs(v2 / tau)), w2)
    slack = 1.0 + tolerances.VELOCITY                      # domain.violated_limits
    violated1 = w1 > p.max_velocity1 * slack
    violated2 = w2 > p.max_velocity2 * slack
    return RelayBatch(parameters=p, gamma=gamma, region=region, alpha=alpha, k=k,
                      T=np.where(rest, 0.0, T * tau), peak_velocity1=w1, peak_velocity2=w2,
                      violated1=violated1, violated2=violated2,
                      reachable=~(violated1 | violated2), t0=t0, t1=t1, t2=t2,
                      T_dimensionless=T, m1=m1, sign2=sign_2)


# ---------------------------------------------------------------------------
# T_v: fixed velocity profiles of the (u, z) plane (velocity_limited.py's
# notation: u = psi', z = I2 phi2', |u'| <= M, |z'| <= 1, |u - z| <= c,
# |z| <= b), piecewise linear, constant after their last knot.

class _Profile:
    """A fixed piecewise-linear profile of s >= 0; integrals and their inverse vectorised."""

    def __init__(self, xs, ys):
        self.xs = np.asarray(xs, dtype=float)
        self.ys = np.asarray(ys, dtype=float)
        widths = np.diff(self.xs)
        self.slopes = np.append(np.diff(self.ys) / widths, 0.0)
        self.areas = np.concatenate([[0.0], np.cumsum(0.5 * (self.ys[:-1] + self.ys[1:])
                                                      * widths)])

    @classmethod
    def of(cls, function, breakpoints):
        """Sample ``function`` (vectorised, PL with kinks among ``breakpoints``) at its knots."""
        xs = sorted({0.0, *(float(x) for x in breakpoints if math.isfinite(x) and x > 0.0)})
        xs = np.array(xs + [2.0 * xs[-1] + 1.0])
        ys = function(xs)
        tail = function(np.array([4.0 * xs[-1] + 2.0]))[0]
        if abs(tail - ys[-1]) > 1e-12 * (abs(tail) + 1.0):
            raise AssertionError('a velocity profile must be constant after its knots')
        return cls(xs, ys)

    @classmethod
    def through(cls, points):
        """Through ``points`` (x, y), constant after the last (velocity_limited._knots)."""
        xs, ys = [], []
        for x, y in points:
            if xs and x <= xs[-1]:
                ys[-1] = y
                continue
            xs.append(x)
            ys.append(y)
        xs.append(2.0 * xs[-1] + 1.0)
        ys.append(ys[-1])
        return cls(xs, ys)

    def negated(self):
        return _Profile(self.xs, -self.ys)

    def value(self, s):
        return np.interp(s, self.xs, self.ys)

    def integral(self, s):
        """Integral from 0 to ``s`` (an array >= 0)."""
        i = np.clip(np.searchsorted(self.xs, s, side='right') - 1, 0, len(self.xs) - 1)
        h = s - self.xs[i]
        return self.areas[i] + h * (self.ys[i] + 0.5 * self.slopes[i] * h)

    def invert(self, area):
        """
        Return the least S >= 0 with integral S = ``area`` (an array >= 0).

        As velocity_limited._invert_integral.
        """
        i = np.clip(np.searchsorted(self.areas, area, side='left') - 1, 0, len(self.xs) - 1)
        rest = area - self.areas[i]
        y0 = self.ys[i]
        k = self.slopes[i]
        with np.errstate(divide='ignore', invalid='ignore'):
            linear = rest / y0
            disc = y0 * y0 + 2.0 * k * rest
            quadratic = 2.0 * rest / (y0 + np.sqrt(np.maximum(disc, 0.0)))
        h = np.where(np.abs(k) * rest <= tolerances.NEWTON * y0 * y0, linear, quadratic)
        return np.where(area > 0.0, self.xs[i] + h, 0.0)


def _family_m_above_1(m, b, c, rho, s):
    """Return (u, z) at s of the arc family member rho, M > 1 (velocity_limited family)."""
    depth = np.minimum(rho, b)
    z = np.minimum(b, np.maximum(-np.minimum(s, depth), s - rho - depth))
    return np.minimum(m * s, z + c), z


def _family_m_below_1(m, b, c, rho, s):
    """Return (u, z) at s of the arc family member rho, M <= 1."""
    u = np.minimum(m * s, np.maximum(2.0 * m * rho - m * s, c - b))
    return u, np.maximum(-np.minimum(s, b), u - c)


def _family_breakpoints(m, b, c, rho):
    """Return a superset of the kinks of family(rho) (an extra point is harmless)."""
    if m > 1.0:
        depth = np.minimum(rho, b)
        return [depth, rho, rho + depth + b, np.full_like(rho, c / (m + 1.0)),
                (c - depth) / m, (c - depth - rho) / (m - 1.0),
                np.full_like(rho, (b + c) / m)]
    points = [rho, (2.0 * m * rho - c + b) / m, np.full_like(rho, (c - b) / m),
              np.full_like(rho, b), np.full_like(rho, c / (m + 1.0))]
    if m < 1.0:
        points.append((c - 2.0 * m * rho) / (1.0 - m))
    return points


class _Geometry:
    """The fixed profiles of one parameter set: face bounds, corners, family members."""

    def __init__(self, parameters):
        p = parameters
        m, b, c = p.M, p.I2 * p.a2, p.J * p.a1
        self.m, self.b, self.c = m, b, c
        self.family = _family_m_above_1 if m > 1.0 else _family_m_below_1
        s_c = c / (m + 1.0)                        # where max(u - z) reaches c
        if s_c > b:
            s_c = (c - b) / m
        self.s_c = s_c
        z_top_bp = [b, (b - c) / m] + ([c / (1.0 - m)] if m < 1.0 else [])
        # the face bounds on the scalar planner's own knots, so that both invert the same
        # sums and give the same T_v to the last bit (plan --batch: JSON as CSV)
        self.u_top, self.z_top, self.w_top = (_Profile(f.xs, f.ys)
                                              for f in _top_profiles(m, b, c))
        rate = min(m, 1.0)
        z_c = -min(s_c, b)
        s_end = s_c + (b - z_c) / rate
        corners = [(self.u_top, self.z_top),
                   (_Profile.through([(0.0, 0.0), (s_c, m * s_c), (s_end, b + c)]),
                    _Profile.through([(0.0, 0.0), (min(b, s_c), -min(b, s_c)), (s_c, z_c),
                                      (s_end, b)]))]
        if m >= 1.0:
            corners.append((_Profile.of(
                lambda s: np.maximum(-m * s, np.minimum(np.minimum(s, b), m * s + c) - c),
                z_top_bp + [c / (m + 1.0), (c - b) / m]), self.z_top))
        for i in range(5):
            rho = np.array([s_c * i / 4.0])
            points = [float(x[0]) for x in _family_breakpoints(m, b, c, rho)]
            corners.append(tuple(
                _Profile.of(lambda s, j=j, rho=rho[0]: self.family(m, b, c, rho, s)[j], points)
                for j in (0, 1)))
        #: the planner's candidates on the faces (each is tried with its mirror too)
        self.corners = corners

    def family_integrals(self, rho, s):
        """(int_0^s u, int_0^s z, u(s), z(s)) of family(rho), all arrays."""
        if self.m > 1.0:
            return self._family_integrals_m_above_1(rho, s)
        m, b, c = self.m, self.b, self.c
        points = np.stack([np.zeros_like(s)] + [np.clip(x, 0.0, s) for x in
                                                _family_breakpoints(m, b, c, rho)] + [s],
                          axis=1)
        points.sort(axis=1)
        u, z = self.family(m, b, c, rho[:, None], points)
        widths = np.diff(points, axis=1)
        int_u = (0.5 * (u[:, 1:] + u[:, :-1]) * widths).sum(axis=1)
        int_z = (0.5 * (z[:, 1:] + z[:, :-1]) * widths).sum(axis=1)
        return int_u, int_z, u[:, -1], z[:, -1]

    def _family_integrals_m_above_1(self, rho, s):
        """
        family_integrals for M > 1 in closed form, without sorting knots.

        z has the ordered knots 0, depth, rho, rho + depth + b; u = M s up to
        the one crossing s_x of M s with z + c (M s - z - c increases, as
        |z'| <= 1 < M), z + c after it.
        """
        m, b, c = self.m, self.b, self.c
        depth = np.minimum(rho, b)
        end = rho + depth + b

        def z_at(x):
            return np.minimum(b, np.maximum(-np.minimum(x, depth), x - rho - depth))

        def z_integral(t):
            total = np.zeros_like(t)
            x0, y0 = np.zeros_like(t), np.zeros_like(t)
            for knot in (depth, rho, end):
                x1 = np.minimum(knot, t)
                y1 = z_at(x1)
                total += 0.5 * (y0 + y1) * (x1 - x0)
                x0, y0 = x1, y1
            return total + b * np.maximum(t - end, 0.0)

        crossing = np.where(
            (m + 1.0) * depth >= c, c / (m + 1.0),
            np.where(m * rho + depth >= c, (c - depth) / m,
                     np.where(m * end - b >= c, (c - depth - rho) / (m - 1.0), (b + c) / m)))
        ramp = np.minimum(s, crossing)
        int_z = z_integral(s)
        int_u = 0.5 * m * ramp * ramp + (int_z - z_integral(ramp)) + c * (s - ramp)
        z_s = z_at(s)
        return int_u, int_z, np.minimum(m * s, z_s + c), z_s


def _bang_coast(g, s0, du, dz, psi_critical):
    """
    Tell where the free coordinate's bang-coast attains D at S0 (velocity_limited._face).

    On the psi face u is at its top profile and z rises at rate 1 to a level
    and stays; on the phi2 face z is at its top and u rises at rate M. The
    motion is admissible when |u - z| <= c at every knot below S0 and at S0
    (both are PL, so that is exact, as velocity_limited._admissible checks).
    """
    if psi_critical:
        fixed, fixed_sign, area, rate, bound = g.u_top, np.copysign(1.0, du), np.abs(dz), 1.0, g.b
        free_sign = np.where(dz < 0.0, -1.0, 1.0)
    else:
        fixed, fixed_sign, area, rate, bound = g.z_top, np.copysign(1.0, dz), np.abs(du), g.m, \
            g.b + g.c
        free_sign = np.where(du < 0.0, -1.0, 1.0)
    disc = s0 * s0 - 2.0 * area / rate                     # velocity_limited._bang_coast
    with np.errstate(invalid='ignore', divide='ignore'):
        level = 2.0 * area / (s0 + np.sqrt(disc))
    ok = (disc >= 0.0) & (level <= bound)
    level = np.where(ok, level, 0.0)
    knee = level / rate
    limit_c = g.c * (1.0 + tolerances.ADMISSIBLE)
    for x, value in zip(fixed.xs, fixed.ys):
        free = free_sign * np.minimum(rate * x, level)
        ok &= ~((x < s0) & (np.abs(fixed_sign * value - free) > limit_c))
    for x in (knee, s0):
        free = free_sign * np.minimum(rate * x, level)
        ok &= np.abs(fixed_sign * fixed.value(x) - free) <= limit_c
    return ok


def _on_face(g, du, dz, s0, face):
    """Tell where the target is attained at S0 on its binding face (velocity_limited._face)."""
    ok = np.zeros(du.shape, dtype=bool)
    for code in (PSI, PHI2):
        rows = np.flatnonzero(face == code)
        if rows.size:
            ok[rows] = _bang_coast(g, s0[rows], du[rows], dz[rows], code == PSI)
    # else two known motions on the face whose tangential displacements bracket D
    rows = np.flatnonzero(~ok)
    du, dz, s0, face = du[rows], dz[rows], s0[rows], face[rows]
    is_psi, is_phi2 = face == PSI, face == PHI2
    sign = np.copysign(1.0, np.where(is_psi, du, np.where(is_phi2, dz, du - dz)))
    n_u = np.where(is_phi2, 0.0, 1.0)
    n_z = np.where(is_psi, 0.0, np.where(is_phi2, 1.0, -1.0))
    t_u = np.where(is_psi, 0.0, 1.0)
    t_z = np.where(is_phi2, 0.0, 1.0)
    target_n = sign * (n_u * du + n_z * dz)
    target_t = t_u * du + t_z * dz
    below = np.zeros(du.shape, dtype=bool)
    above = np.zeros(du.shape, dtype=bool)
    integrals = {}
    for u, z in g.corners:
        for profile in (u, z):
            if id(profile) not in integrals:
                integrals[id(profile)] = profile.integral(s0)
        iu, iz = integrals[id(u)], integrals[id(z)]
        slack = target_n - tolerances.FACE * (np.abs(target_n) + np.abs(iu) + np.abs(iz))
        normal = n_u * iu + n_z * iz
        t = t_u * iu + t_z * iz
        for mirror in (1.0, -1.0):                 # the candidate and its mirror
            on = sign * mirror * normal >= slack
            below |= on & (mirror * t <= target_t)
            above |= on & (mirror * t >= target_t)
    ok[rows] = below & above
    return ok


def _arc(g, du, dz, s0):
    """
    Newton's method on (rho, S) for family(rho) reaching D at S (velocity_limited._arc).

    Vectorised over rows; returns S (NaN where it did not converge).
    """
    s_c = g.s_c
    scale = np.maximum(np.maximum(np.abs(du), np.abs(dz)), 1e-300)
    best_err = np.full(du.shape, np.inf)
    rho = np.zeros(du.shape)
    for i in range(9):
        trial = np.full(du.shape, s_c * i / 8.0)
        iu, iz, _, _ = g.family_integrals(trial, s0)
        err = (iu - du) ** 2 + (iz - dz) ** 2
        better = err < best_err
        best_err = np.where(better, err, best_err)
        rho = np.where(better, trial, rho)
    s = s0.copy()
    step = tolerances.FINITE_DIFFERENCE * s_c
    result = np.full(du.shape, np.nan)
    active = np.ones(du.shape, dtype=bool)
    for _ in range(40):
        index = np.flatnonzero(active)
        if index.size == 0:
            break
        r, half = rho[index], s[index]
        iu, iz, a_s, b_s = g.family_integrals(r, half)
        ru, rz = iu - du[index], iz - dz[index]
        done = ((np.abs(ru) <= tolerances.NEWTON * scale[index])
                & (np.abs(rz) <= tolerances.NEWTON * scale[index]))
        result[index[done]] = half[done]
        lo, hi = np.maximum(r - step, 0.0), np.minimum(r + step, s_c)
        iu_lo, iz_lo, _, _ = g.family_integrals(lo, half)
        iu_hi, iz_hi, _, _ = g.family_integrals(hi, half)
        with np.errstate(divide='ignore', invalid='ignore'):
            a_r = (iu_hi - iu_lo) / (hi - lo)
            b_r = (iz_hi - iz_lo) / (hi - lo)
            det = a_r * b_s - a_s * b_r
            d_rho = -(ru * b_s - a_s * rz) / det
            d_s = -(a_r * rz - ru * b_r) / det
        stuck = (hi <= lo) | (det == 0.0) | ~np.isfinite(d_rho) | ~np.isfinite(d_s)
        active[index[done | stuck]] = False
        moving = ~(done | stuck)
        rho[index[moving]] = np.clip(r + d_rho, 0.0, s_c)[moving]
        s[index[moving]] = np.maximum(half + d_s, 0.5 * half)[moving]
    index = np.flatnonzero(active)
    if index.size:
        iu, iz, _, _ = g.family_integrals(rho[index], s[index])
        accept = ((np.abs(iu - du[index]) <= tolerances.NEWTON_ACCEPT * scale[index])
                  & (np.abs(iz - dz[index]) <= tolerances.NEWTON_ACCEPT * scale[index]))
        result[index[accept]] = s[index][accept]
    return result


@lru_cache(maxsize=16)
def _geometry(parameters):
    return _Geometry(parameters)


@dataclass
class VelocityLimitedTimes:
    """
    T_v of n targets, as arrays.

    ``T`` (s), ``T_star`` (s, the relay's T*), ``min_time_attainable``
    (T_v = T* within tolerances.ATTAINABLE) and ``critical`` (codes of
    CRITICAL_NAMES: the binding face psi, phi2, phi1, the arc, or 'planner'
    where the per-target planner gave the answer).
    """

    T: np.ndarray
    T_star: np.ndarray
    min_time_attainable: np.ndarray
    critical: np.ndarray


def velocity_limited_times(parameters, start1, start2, target1, target2):
    """T_v for arrays of starts and targets at rest (rad, finite): VelocityLimitedTimes."""
    p = parameters
    s1, s2, g1, g2 = (np.asarray(a, dtype=float) for a in (start1, start2, target1, target2))
    d1 = g1 - s1
    d2 = g2 - s2
    psi = p.J * d1 + p.I2 * d2
    t_star = 2.0 * np.sqrt(np.maximum(np.abs(psi) / p.M, p.I2 * np.abs(d2)))
    g = _geometry(p)
    du = 0.5 * psi                                 # half displacements (u, z)
    dz = 0.5 * p.I2 * d2
    s_u = g.u_top.invert(np.abs(du))
    s_z = g.z_top.invert(np.abs(dz))
    s_w = g.w_top.invert(np.abs(du - dz))
    s0 = np.maximum(np.maximum(s_u, s_z), s_w)
    face = np.where(s0 == s_u, PSI, np.where(s0 == s_z, PHI2, PHI1)).astype(np.int8)
    moving = t_star > 0.0
    on_face = _on_face(g, du, dz, s0, face) | ~moving
    s_half = np.where(on_face, s0, np.nan)
    critical = np.where(on_face, face, ARC).astype(np.int8)
    arc = np.flatnonzero(~on_face)
    if arc.size:
        best = np.full(arc.size, np.inf)
        for sign in (1.0, -1.0):
            a_du, a_dz = sign * du[arc], sign * dz[arc]
            allowed = a_du >= 0.0 if g.m > 1.0 else a_du - a_dz >= 0.0
            rows = np.flatnonzero(allowed)
            if rows.size == 0:
                continue
            found = _arc(g, a_du[rows], a_dz[rows], s0[arc][rows])
            valid = np.isfinite(found) & (found >= s0[arc][rows] * (1.0 - tolerances.TIME))
            best[rows[valid]] = np.minimum(best[rows[valid]], found[valid])
        solved = np.isfinite(best)
        s_half[arc[solved]] = best[solved]
        at_face = solved & (best <= s0[arc] * (1.0 + tolerances.TIME))
        critical[arc[at_face]] = face[arc[at_face]]
    tau = p.time_scale
    T = (2.0 * s_half) * tau
    T_star = t_star * tau
    left = np.flatnonzero(np.isnan(T))
    for i in left:
        # the per-target planner for what Newton did not settle (raises as it does)
        plan = plan_velocity_limited(p, (s1.flat[i], s2.flat[i]), (g1.flat[i], g2.flat[i]))
        T[i] = plan.T
        critical[i] = PLANNER
    attainable = np.abs(T - T_star) <= tolerances.ATTAINABLE * T_star
    return VelocityLimitedTimes(T=T, T_star=T_star, min_time_attainable=attainable,
                                critical=critical)


# ---------------------------------------------------------------------------
# The maps of the domain pictures, vectorised (planner.py has them target by target).

def attainable_boundary(parameters, count=144, iterations=40):
    """
    Boundary of the set where T* is attainable within the velocity limits (rad).

    As planner.attainable_boundary (the set is star-shaped and contains
    R(M*); bisection on ``min_time_attainable`` along ``count`` rays), with
    every ray bisected at once. Returns the angles and the points (count x 2).
    """
    from twolink_reach_ros.core.domain import boundary
    angles, inner, _, _ = boundary(parameters, count)
    direction = np.column_stack([np.cos(angles), np.sin(angles)])
    zeros = np.zeros(len(angles))

    def attainable(radius):
        target = radius[:, None] * direction
        return velocity_limited_times(parameters, zeros, zeros, target[:, 0],
                                      target[:, 1]).min_time_attainable
    low = np.hypot(inner[:, 0], inner[:, 1])       # R(M*) lies inside
    high = 2.0 * low
    grow = attainable(high)
    while grow.any():
        low = np.where(grow, high, low)
        high = np.where(grow, 2.0 * high, high)
        grow &= attainable(high)
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        inside = attainable(middle)
        low = np.where(inside, middle, low)
        high = np.where(inside, high, middle)
    return angles, low[:, None] * direction


def time_ratio_grid(parameters, xs, ys):
    """T_v / T* on the grid ``xs`` x ``ys`` of displacements (rad); 1 at the origin."""
    x, y = np.meshgrid(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float))
    zeros = np.zeros(x.size)
    times = velocity_limited_times(parameters, zeros, zeros, x.ravel(), y.ravel())
    with np.errstate(invalid='ignore', divide='ignore'):
        ratio = times.T / times.T_star
    return np.where(times.T_star > 0.0, ratio, 1.0).reshape(x.shape)
