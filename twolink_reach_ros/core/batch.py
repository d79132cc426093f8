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
  the velocity limits (:mod:`velocity_limited`), for arrays of targets at
  rest. It shares the geometry of :mod:`minimum_time` (its face lines from
  rest, its vertices, its arc family from rest), taken the way a rest start
  allows: a minimum-time motion from rest can be symmetric in time, so the
  face bounds of the reachable set of half displacements are integrals of
  the fixed profiles of the first half, inverted in closed form; a target on
  a face (the bound is attained by a known admissible motion or a convex
  combination of two) has T_v = twice the bound. A target in the arc sector
  is solved by a vectorised Newton's method on the exact integrals of the
  family's members, parametrised by their turn. The few rows where that
  does not converge are handed to :func:`velocity_limited.plan_velocity_limited`.
  The tests compare T_v with that per-target planner (minimum_time's faces
  and arcs over the whole motion) within 1e-9 relative. The maps of the
  domain pictures use it.
- :func:`planner_times`: the same T_v row by row from the one scalar planner
  (minimum_time's compiled solve, without building the path), hence
  plan_velocity_limited's to the last bit: what ``plan --batch --format
  csv`` prints, so that its numbers are those of the JSON lines.

Inside R(M*) the relay keeps the velocity limits and nothing is faster than
T*, so T_v = T exactly there and nothing else is computed.

Angles in rad, times in s and velocities in rad/s at this module's boundary.
"""

from dataclasses import dataclass
from functools import lru_cache
import math

import numpy as np

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.arcs import Arc, cone_is_arc
from twolink_reach_ros.core.faces import rest_profile, VERTICES
from twolink_reach_ros.core.minimum_time import rest_minimum_times
from twolink_reach_ros.core.relay import decoupled_squares, region_codes
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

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
# T_v: fixed velocity profiles of the (u, z) plane (minimum_time.py's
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
    def envelope(cls, lines):
        """Return the lower envelope of the lines (a, s) = a + s x on x >= 0 (constant at last)."""
        ordered = sorted(lines, key=lambda line: -line[1])
        hull = []                                   # (a, s, where it takes over)
        for a, s in ordered:
            start = 0.0
            while hull:
                a0, s0, x0 = hull[-1]
                start = (a - a0) / (s0 - s) if s0 != s else (math.inf if a >= a0 else 0.0)
                if start <= x0:
                    hull.pop()
                    start = 0.0
                else:
                    break
            if math.isfinite(start):
                hull.append((a, s, start))
        if hull[-1][1] != 0.0:
            raise AssertionError('a velocity profile must be constant after its knots')
        xs = [x for _, _, x in hull]
        return cls.of(lambda x: np.min([a + s * x for a, s, _ in hull], axis=0), xs)

    @classmethod
    def combination(cls, a, first, e, second):
        """Return a first + e second, on the union of their knots."""
        xs = np.union1d(first.xs, second.xs)
        return cls(xs, a * first.value(xs) + e * second.value(xs))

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

        On the piece of the profile that holds it, the integral is quadratic.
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


class _Geometry:
    """
    The fixed profiles of one parameter set from rest: face bounds, corners, family members.

    All of it is minimum_time's geometry at a start at rest, on the first
    half [0, S] of a motion (S = T / 2, the second half mirrors it): the
    face profiles are the envelopes of faces.rest_profile's lines,
    the corners the vertex paths of its non-arc cones (VERTICES), and the
    family the members of its Arc from rest, parametrised by their turn
    rho: the tracker falls at its rate r (to its floor) until rho, then
    rises at r (to its cap), and the leader is min(G, x + c) with G its box
    profile (sg s, and at most b for M < 1). The family is the one of the
    cone A+ (next to +psi for M > 1, to +phi2 for M < 1); rho runs from 0
    (the leader's face) to s_c, where max (u - z) reaches c (the phi1 face).
    """

    def __init__(self, parameters):
        p = parameters
        m, b, c = p.M, p.I2 * p.a2, p.J * p.a1
        self.m, self.b, self.c = m, b, c
        self.u_top, self.z_top, self.w_top = (_Profile.envelope(rest_profile(face, m, b, c))
                                              for face in (0, 1, 2))
        self.s_c = float(self.w_top.xs[-2])          # the last knot: w_top reaches c
        arc = Arc(m, b, c, 0.0, 0.0)
        self.rate, self.depth, self.cap, self.lead = arc.r, arc.depth, arc.cap, arc.sg
        self.tracker_is_z = arc.tracker_is_z
        self.lead_cap = math.inf if arc.tracker_is_z else b    # G = min(t, b) leads z
        # the vertex paths of the cones that are not cut off (from rest the
        # profile of face k + 3 is face k's), and family members
        top = (self.u_top, self.z_top, self.w_top)
        corners = []
        for cone in range(6):
            if not cone_is_arc(m, cone):
                (ua, ub), (za, zb) = VERTICES[cone]
                first, second = top[cone % 3], top[(cone + 1) % 3]
                corners.append((_Profile.combination(ua, first, ub, second),
                                _Profile.combination(za, first, zb, second)))
        for i in range(5 if m != 1.0 else 0):            # (M = 1: no arc)
            rho = np.array([self.s_c * i / 4.0])
            points = [float(x[0]) for x in self._family_knots(rho)]
            corners.append(tuple(
                _Profile.of(lambda s, j=j, rho=rho[0]: self.family(rho, s)[j], points)
                for j in (0, 1)))
        #: the planner's candidates on the faces (each is tried with its mirror too)
        self.corners = corners

    def family(self, rho, s):
        """Return (u, z) at s of the family member that turns at rho (arrays)."""
        r, c = self.rate, self.c
        turn = np.maximum(-r * rho, -self.depth)
        x = np.where(s <= rho, np.maximum(-r * s, -self.depth),
                     np.minimum(self.cap, turn + r * (s - rho)))
        y = np.minimum(np.minimum(self.lead * s, self.lead_cap), x + c)
        return (y, x) if self.tracker_is_z else (x, y)

    def _family_knots(self, rho):
        """Return the kinks of the tracker and of G of family(rho), as arrays."""
        r = self.rate
        turn = np.maximum(-r * rho, -self.depth)
        knots = [rho, np.full_like(rho, self.depth / r), rho + (self.cap - turn) / r]
        if math.isfinite(self.lead_cap):
            knots.append(np.full_like(rho, self.lead_cap / self.lead))
        return knots

    def family_integrals(self, rho, s):
        """
        Return (int_0^s u, int_0^s z, u(s), z(s)) of family(rho), all arrays, exactly.

        Between the kinks of the tracker and of G both are linear, so y =
        min(G, x + c) has at most one more kink in each interval, where they
        cross: with those, the trapezoids are exact.
        """
        points = np.stack([np.zeros_like(s)] + [np.clip(x, 0.0, s) for x in
                                                self._family_knots(rho)] + [s], axis=1)
        points.sort(axis=1)
        rho = rho[:, None]
        u, z = self.family(rho, points)
        x = z if self.tracker_is_z else u
        gap = np.minimum(self.lead * points, self.lead_cap) - x - self.c   # G - (x + c)
        with np.errstate(divide='ignore', invalid='ignore'):
            where = points[:, :-1] + (points[:, 1:] - points[:, :-1]) * gap[:, :-1] / (
                gap[:, :-1] - gap[:, 1:])
        crossing = np.where(gap[:, :-1] * gap[:, 1:] < 0.0, where, points[:, :-1])
        points = np.sort(np.concatenate([points, crossing], axis=1), axis=1)
        u, z = self.family(rho, points)
        widths = np.diff(points, axis=1)
        int_u = (0.5 * (u[:, 1:] + u[:, :-1]) * widths).sum(axis=1)
        int_z = (0.5 * (z[:, 1:] + z[:, :-1]) * widths).sum(axis=1)
        return int_u, int_z, u[:, -1], z[:, -1]


def _bang_coast(g, s0, du, dz, psi_critical):
    """
    Tell where the free coordinate's bang-coast attains D at S0 (a motion on the face).

    On the psi face u is at its top profile and z rises at rate 1 to a level
    and stays; on the phi2 face z is at its top and u rises at rate M. The
    motion is admissible when |u - z| <= c at every knot below S0 and at S0
    (both are PL, so that is exact).
    """
    if psi_critical:
        fixed, fixed_sign, area, rate, bound = g.u_top, np.copysign(1.0, du), np.abs(dz), 1.0, g.b
        free_sign = np.where(dz < 0.0, -1.0, 1.0)
    else:
        fixed, fixed_sign, area, rate, bound = g.z_top, np.copysign(1.0, dz), np.abs(du), g.m, \
            g.b + g.c
        free_sign = np.where(du < 0.0, -1.0, 1.0)
    disc = s0 * s0 - 2.0 * area / rate                     # the level of the bang-coast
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
    """Tell where the target is attained at S0 on its binding face (minimum_time.solve's ends)."""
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
    Newton's method on (rho, S) for family(rho) reaching D at S.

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
            # the family is A+'s: next to +psi for M > 1, to +phi2 (and -phi1) for M <= 1
            allowed = a_du >= 0.0 if g.m > 1.0 else a_dz - a_du >= 0.0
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


#: minimum_time's names of what binds as codes (no motion: psi, as velocity_limited_times)
_CRITICAL_CODES = {'psi': PSI, 'phi2': PHI2, 'phi1': PHI1, 'arc': ARC, 'rest': PSI}


def planner_times(parameters, start1, start2, target1, target2):
    """
    T_v for arrays of starts and targets at rest (rad, finite), as the planner gives it.

    Returns VelocityLimitedTimes whose ``T`` and ``min_time_attainable`` are
    ``plan_velocity_limited(...).T`` and ``.min_time_attainable`` of every
    row to the last bit: row by row, minimum_time's compiled solve without
    its path (the minimum time is the same number as the plan's duration).
    Where that time is T* to rounding (tolerances.SEGMENT) but not T*
    itself and one of the two relays keeps the velocity limits, the planner
    may take the relay instead (T* is its duration), a choice that needs
    the whole plan: those rows are planned.
    """
    p = parameters
    s1, s2, g1, g2 = (np.asarray(a, dtype=float).ravel()
                      for a in (start1, start2, target1, target2))
    d1 = g1 - s1                                   # as plan_velocity_limited, row by row
    d2 = g2 - s2
    psi, s_psi, s_2 = decoupled_squares(p, d1, d2)
    t_star = 2.0 * np.sqrt(np.maximum(s_psi, s_2))     # (3.3), (3.6)
    dz = p.I2 * d2
    m, b, c = p.M, p.I2 * p.a2, p.J * p.a1
    solved, names = rest_minimum_times(m, b, c, psi.tolist(), dz.tolist())
    times = np.array(solved, dtype=float)
    critical = np.array([_CRITICAL_CODES[name] for name in names], dtype=np.int8)
    tau = p.time_scale
    T = times * tau
    T_star = t_star * tau
    near = np.flatnonzero((np.abs(times - t_star) <= tolerances.SEGMENT * t_star)
                          & (T != T_star))
    if near.size:
        # the planner takes the relay only where one of its two keeps the velocity limits
        # (relay_batch's verdicts are plan_relay's to the bit): those rows are planned
        keeps = np.zeros(near.size, dtype=bool)
        for gamma in (0, 1):
            keeps |= relay_batch(p, s1[near], s2[near], g1[near], g2[near], gamma).reachable
        for i in near[keeps].tolist():
            T[i] = plan_velocity_limited(p, (s1[i], s2[i]), (g1[i], g2[i])).T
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
