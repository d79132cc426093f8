"""
An oracle for the tests: the minimum time from rest by symmetric half paths.

This was the package's rest-to-rest planner before the one planner from any
state (twolink_reach_ros/core/minimum_time.py) replaced it: a second,
independent construction of T_v that the tests compare with the package's
(test_moving_start, test_batch). It returns the time and what
binds, not a motion. Its construction, as it was documented:

In the dimensionless variables (2.6) write ``u = psi' = J phi1' + I2 phi2'``
and ``z = I2 phi2'`` (minimum_time.py). Then ``u' = M1``, ``z' = M2``
(2.7), the torque limits (2.10) are the box ``|u'| <= M``, ``|z'| <= 1``,
and the velocity limits (2.11) are the parallelogram

    P:  |u - z| <= c = J a1   (phi1' = (u - z) / J),   |z| <= b = I2 a2.

The displacements are ``psi^T = int u`` and ``I2 phi2^T = int z``.

Facts the planner rests on (derived here, checked against a linear-program
transcription in the tests):

1. The constraints are convex and invariant under time reversal, so the
   average of a motion and its reverse is admissible with the same
   displacement: some minimum-time motion is symmetric, u(t) = u(T - t),
   z(t) = z(T - t). The planner builds a *half path* on [0, S], S = T / 2,
   from rest to any velocity, with half the displacement, and mirrors it.
2. The velocities reachable at time s (with a return to rest in the same
   time) form Q(s) = P intersected with the box |u| <= M s, |z| <= s, and
   the reachable set of half displacements R(S) is convex, growing in S.
   Its support function in a direction n is the integral of max over Q(s)
   of n.(u, z) whenever the pointwise maximiser is an admissible path.
   The edges of Q(s) have only the normals (1, 0), (0, 1) and (1, -1)
   (psi, phi2 and phi1), so R(S) has flat faces with these normals
   (one coordinate *critical*, the other free in a range) joined by
   corners, except in one pair of opposite sectors where the pointwise
   maximiser would slew too fast: between the psi and phi1 normals when
   M > 1 (u climbs faster than z can follow), between the phi2 and phi1
   normals when M < 1. There the boundary is an arc traced by a
   one-parameter family of paths (``_family``).
3. The minimum time is therefore either the largest of three closed-form
   face bounds (each coordinate alone at its pointwise maximal velocity
   profile), or the point where the arc sweeps through the target, found
   by Newton's method on the two scalars (family parameter, S).

On a face the construction looks for a known motion that reaches the
target: the free coordinate bang-coast-bang, else a convex combination of
the two known motions of the face that bracket the target (admissible by
convexity); when none does, the target is beyond an arc.

What is exact: on a face, T_v equals a closed-form lower bound (no motion
can do better than the pointwise velocity maximum of the critical
coordinate) and is attained, so it is optimal by construction. On an arc,
the equations are piecewise quadratic and Newton's method solves them to
rounding; optimality there rests on the arc family being the extremal one,
which is derived, not proved, and is checked against the linear program
(tests, bench).
"""

from bisect import bisect_right
from functools import lru_cache
import math

from twolink_reach_ros.core import tolerances


class _PL:
    """A continuous piecewise-linear function given by its knots (sorted xs)."""

    __slots__ = ('xs', 'ys')

    def __init__(self, xs, ys):
        self.xs = xs
        self.ys = ys

    def __call__(self, x):
        xs = self.xs
        if x <= xs[0]:
            return self.ys[0]
        if x >= xs[-1]:
            return self.ys[-1]
        i = bisect_right(xs, x) - 1
        x0, x1 = xs[i], xs[i + 1]
        y0, y1 = self.ys[i], self.ys[i + 1]
        return y0 + (y1 - y0) * (x - x0) / (x1 - x0)

    def integral(self, upto):
        """Integral from xs[0] to ``upto`` (exact, trapezoids)."""
        xs, ys = self.xs, self.ys
        total = 0.0
        for i in range(len(xs) - 1):
            x0, x1 = xs[i], xs[i + 1]
            if x0 >= upto:
                break
            if x1 > upto:
                y1 = ys[i] + (ys[i + 1] - ys[i]) * (upto - x0) / (x1 - x0)
                return total + 0.5 * (ys[i] + y1) * (upto - x0)
            total += 0.5 * (ys[i] + ys[i + 1]) * (x1 - x0)
        return total

    def shifted(self, offset):
        return _PL(self.xs, [y + offset for y in self.ys])

    def negated(self):
        return _PL(self.xs, [-y for y in self.ys])


def _values(f, xs):
    """Return ``f(x)`` for the sorted ``xs`` in one pass (the same numbers as f(x))."""
    fx, fy = f.xs, f.ys
    first, last = fx[0], len(fx) - 1
    out = []
    i = 0
    for x in xs:
        if x <= first:
            out.append(fy[0])
        elif x >= fx[last]:
            out.append(fy[last])
        else:
            while fx[i + 1] <= x:
                i += 1
            x0, y0 = fx[i], fy[i]
            out.append(y0 + (fy[i + 1] - y0) * (x - x0) / (fx[i + 1] - x0))
    return out


def _combine(f, g, take_min):
    """Pointwise min (``take_min``) or max of two PL functions on one horizon."""
    xs = sorted(set(f.xs).union(g.xs))
    fv = _values(f, xs)
    gv = _values(g, xs)
    out_x = [xs[0]]
    out_y = [min(fv[0], gv[0]) if take_min else max(fv[0], gv[0])]
    for i in range(1, len(xs)):
        d0 = fv[i - 1] - gv[i - 1]
        d1 = fv[i] - gv[i]
        if (d0 < 0.0 < d1) or (d1 < 0.0 < d0):
            x = xs[i - 1] + (xs[i] - xs[i - 1]) * d0 / (d0 - d1)
            if xs[i - 1] < x < xs[i]:
                out_x.append(x)
                out_y.append(fv[i - 1] + (fv[i] - fv[i - 1]) * (x - xs[i - 1])
                             / (xs[i] - xs[i - 1]))
        out_x.append(xs[i])
        out_y.append(min(fv[i], gv[i]) if take_min else max(fv[i], gv[i]))
    return _PL(out_x, out_y)


def _pmin(*fs):
    result = fs[0]
    for f in fs[1:]:
        result = _combine(result, f, True)
    return result


def _pmax(*fs):
    result = fs[0]
    for f in fs[1:]:
        result = _combine(result, f, False)
    return result


def _knots(horizon, points):
    """PL function on [0, H] through ``points`` (x, y), constant after the last."""
    xs, ys = [], []
    for x, y in points:
        if x >= horizon:
            break
        if xs and x <= xs[-1]:
            ys[-1] = y
            continue
        xs.append(x)
        ys.append(y)
    # value at H by linear extension of the last given piece
    if len(points) > len(xs):
        x0, y0 = xs[-1], ys[-1]
        x1, y1 = points[len(xs)]
        ys_h = y0 + (y1 - y0) * (horizon - x0) / (x1 - x0) if x1 > x0 else y1
    else:
        ys_h = ys[-1]
    xs.append(horizon)
    ys.append(ys_h)
    return _PL(xs, ys)


class _Geometry:
    """Dimensionless data of the problem in the (u, z) velocity plane."""

    __slots__ = ('M', 'b', 'c', 'H', 'ramp_M', 'ramp_1', 'const_b', 's_c', 'rate', '_z_top')

    def __init__(self, m, b, c, horizon):
        self.M, self.b, self.c, self.H = m, b, c, horizon
        self.ramp_M = _PL([0.0, horizon], [0.0, m * horizon])
        self.ramp_1 = _PL([0.0, horizon], [0.0, horizon])
        self.const_b = _PL([0.0, horizon], [b, b])
        # s_c: where max(u - z) = M s + min(s, b) reaches c (phi1' = a1)
        s_c = c / (m + 1.0)
        if s_c > b:
            s_c = (c - b) / m
        self.s_c = s_c
        self.rate = min(m, 1.0)
        self._z_top = None

    def z_top(self):
        """Max z over Q(s): min(s, b, M s + c) (made once: the corners need it too)."""
        if self._z_top is None:
            self._z_top = _pmin(self.ramp_1, self.const_b, self.ramp_M.shifted(self.c))
        return self._z_top

    def u_top(self):
        """Max u over Q(s): min(M s, z_top + c)."""
        return _pmin(self.ramp_M, self.z_top().shifted(self.c))

    def w_top(self):
        """Max u - z over Q(s): min(M s + min(s, b), c)."""
        m = _pmin(self.ramp_1, self.const_b)
        s = _PL(m.xs, [self.M * x + y for x, y in zip(m.xs, m.ys)])
        return _pmin(s, _PL([0.0, self.H], [self.c, self.c]))

    def corner1(self):
        """Max z, then max u (the corner between the phi2 and psi faces)."""
        z = self.z_top()
        return _pmin(self.ramp_M, z.shifted(self.c)), z

    def corner2(self):
        """Max z, then min u (admissible for M >= 1)."""
        z = self.z_top()
        return _pmax(self.ramp_M.negated(), z.shifted(-self.c)), z

    def corner_w(self):
        """Max u - z, then max u: on phi1' = a1 both rise at min(M, 1)."""
        m, b, c, horizon, s_c, r = self.M, self.b, self.c, self.H, self.s_c, self.rate
        z_c = -min(s_c, b)
        s_end = s_c + (b - z_c) / r
        z = _knots(horizon, [(0.0, 0.0), (min(b, s_c), -min(b, s_c)), (s_c, z_c), (s_end, b)])
        u = _knots(horizon, [(0.0, 0.0), (s_c, m * s_c), (s_end, b + c)])
        return u, z

    def family(self, rho):
        """
        Return the arc family member at ``rho`` in [0, s_c] (module docstring, 2).

        M > 1: z falls at rate 1 (to -b at most) until rho, then rises at rate
        1 (to b); u = min(M s, z + c). M <= 1: u rises at rate M until rho,
        then falls at rate M to c - b at least; z = max(-min(s, b), u - c).
        """
        m, b, c, horizon = self.M, self.b, self.c, self.H
        if m > 1.0:
            depth = min(rho, b)
            pts = [(0.0, 0.0)]
            if rho > 0.0:
                pts.append((depth, -depth))
                if rho > depth:
                    pts.append((rho, -depth))
            pts.append((rho + depth + b, b))
            z = _knots(horizon, pts)
            return _pmin(self.ramp_M, z.shifted(c)), z
        tent = _knots(horizon, [(0.0, 2.0 * m * rho), (horizon, 2.0 * m * rho - m * horizon)])
        u = _pmin(self.ramp_M, _pmax(tent, _PL([0.0, horizon], [c - b, c - b])))
        z = _pmax(_pmin(self.ramp_1, self.const_b).negated(), u.shifted(-c))
        return u, z


def _invert_integral(f, target):
    """Least S >= 0 with int_0^S f = target, for PL f >= 0 constant after its knots."""
    if target <= 0.0:
        return 0.0
    xs, ys = f.xs, f.ys
    total = 0.0
    for i in range(len(xs) - 1):
        x0, x1, y0, y1 = xs[i], xs[i + 1], ys[i], ys[i + 1]
        piece = 0.5 * (y0 + y1) * (x1 - x0)
        if total + piece >= target:
            rest = target - total
            k = (y1 - y0) / (x1 - x0)
            # y0 h + k h^2 / 2 = rest
            if abs(k) * rest <= tolerances.NEWTON * y0 * y0:
                h = rest / y0
            else:
                disc = y0 * y0 + 2.0 * k * rest
                h = 2.0 * rest / (y0 + math.sqrt(max(disc, 0.0)))
            return x0 + h
        total += piece
    return xs[-1] + (target - total) / ys[-1]


def minimum_time(parameters, start, target):
    """
    Return (T_v in s, what binds) from ``start`` to ``target`` (rad, at rest), by half paths.

    What binds: 'psi', 'phi2', 'phi1' (a face) or 'arc', as the package's
    planner names it; 'rest' when start is target.
    """
    p = parameters
    d1 = target[0] - start[0]
    d2 = target[1] - start[1]
    psi = p.J * d1 + p.I2 * d2
    if psi == 0.0 and d2 == 0.0:
        return 0.0, 'rest'
    b = p.I2 * p.a2
    c = p.J * p.a1
    # half displacements in (u, z): int u = psi / 2, int z = I2 phi2 / 2
    s_half, _, _, critical = _solve(p.M, b, c, (0.5 * psi, 0.5 * p.I2 * d2))
    return 2.0 * s_half * p.time_scale, critical


def _horizon(m, b, c, s_half):
    """Return a horizon after which every profile used is constant (and > S)."""
    r = min(m, 1.0)
    return 4.0 * (b + c) / r + 4.0 * (b + c) + 2.0 * s_half + 1.0


def _solve(m, b, c, half):
    """Minimum half time S and half path (u, z) with int (u, z) = D."""
    du, dz = half
    dw = du - dz
    # face bounds: each coordinate alone at its pointwise maximal profile
    u_top, z_top, w_top = _top_profiles(m, b, c)
    s_u = _invert_integral(u_top, abs(du))
    s_z = _invert_integral(z_top, abs(dz))
    s_w = _invert_integral(w_top, abs(dw))
    s0 = max(s_u, s_z, s_w)
    g = _Geometry(m, b, c, _horizon(m, b, c, s0))
    # a face: S0 is attained when a known motion on the binding face reaches D
    found = _face(g, half, s0, s_u, s_z)
    if found is not None:
        return found
    # else the arc: the family (or its mirror) sweeps through D at S >= S0
    best = None
    for sign in (1.0, -1.0):
        if m > 1.0 and sign * du < 0.0 or m <= 1.0 and sign * dw < 0.0:
            continue
        found = _arc(g, (sign * du, sign * dz), s0)
        if found is not None and found[0] >= s0 * (1.0 - tolerances.TIME) and (
                best is None or found[0] < best[0]):
            best = found + (sign,)
    if best is None:
        raise RuntimeError('oracles.halfpath: no motion found '
                           f'(M={m}, b={b}, c={c}, D={half}, S0={s0})')
    s_half, rho, sign = best
    u, z = g.family(rho)
    if sign < 0.0:
        u, z = u.negated(), z.negated()
    arc = s_half > s0 * (1.0 + tolerances.TIME)
    return s_half, u, z, ('arc' if arc else _face_name(s0, s_u, s_z))


@lru_cache(maxsize=16)
def _top_profiles(m, b, c):
    """
    Return the maximal profiles (u_top, z_top, w_top) on the horizon of S = 0.

    They depend on the arm alone, so each arm builds them once (the _PL
    functions are never changed in place).
    """
    g = _Geometry(m, b, c, _horizon(m, b, c, 0.0))
    return g.u_top(), g.z_top(), g.w_top()


def _face_name(s0, s_u, s_z):
    if s0 == s_u:
        return 'psi'
    return 'phi2' if s0 == s_z else 'phi1'


def _arc(g, half, s0):
    """Newton's method on (rho, S) for family(rho) reaching D at S; or None."""
    s_c = g.s_c
    if s_c <= 0.0:
        return None
    du, dz = half
    scale = max(abs(du), abs(dz), 1e-300)
    # starting point: the family member at S0 nearest to D
    best = None
    for k in range(9):
        rho = s_c * k / 8.0
        u, z = g.family(rho)
        ru, rz = u.integral(s0) - du, z.integral(s0) - dz
        err = ru * ru + rz * rz
        if best is None or err < best[0]:
            best = (err, rho)
    rho, s_half = best[1], s0
    h_rho = tolerances.FINITE_DIFFERENCE * s_c
    for _ in range(40):
        u, z = g.family(rho)
        ru, rz = u.integral(s_half) - du, z.integral(s_half) - dz
        if abs(ru) <= tolerances.NEWTON * scale and abs(rz) <= tolerances.NEWTON * scale:
            return s_half, rho
        # Jacobian: d/dS = velocity at S; d/drho by central differences
        a_s, b_s = u(s_half), z(s_half)
        lo, hi = max(rho - h_rho, 0.0), min(rho + h_rho, s_c)
        if hi <= lo:
            return None
        u1, z1 = g.family(lo)
        u2, z2 = g.family(hi)
        a_r = (u2.integral(s_half) - u1.integral(s_half)) / (hi - lo)
        b_r = (z2.integral(s_half) - z1.integral(s_half)) / (hi - lo)
        det = a_r * b_s - a_s * b_r
        if det == 0.0:
            return None
        d_rho = -(ru * b_s - a_s * rz) / det
        d_s = -(a_r * rz - ru * b_r) / det
        # damped step, kept in the domain
        step = 1.0
        new_rho = min(max(rho + step * d_rho, 0.0), s_c)
        new_s = max(s_half + step * d_s, 0.5 * s_half)
        rho, s_half = new_rho, new_s
    u, z = g.family(rho)
    ru, rz = u.integral(s_half) - du, z.integral(s_half) - dz
    if (abs(ru) <= tolerances.NEWTON_ACCEPT * scale
            and abs(rz) <= tolerances.NEWTON_ACCEPT * scale):
        return s_half, rho
    return None


def _bang_coast(s_half, area, rate, bound):
    """Level L of the half profile sign * min(rate s, L) with integral ``area``."""
    disc = s_half * s_half - 2.0 * area / rate
    if disc < 0.0:
        return None
    level = 2.0 * area / (s_half + math.sqrt(disc))   # rate (S - sqrt(disc)), stably
    return level if level <= bound else None


def _admissible(g, s_half, u, z, tol=tolerances.ADMISSIBLE):
    """Check that the half paths keep |u - z| <= c, |z| <= b, |u'| <= M, |z'| <= 1."""
    xs = sorted(x for x in set(u.xs).union(z.xs) if x < s_half) + [s_half]
    m, b, c = g.M, g.b, g.c
    prev = None
    for x, uu, zz in zip(xs, _values(u, xs), _values(z, xs)):
        if abs(uu - zz) > c * (1.0 + tol) or abs(zz) > b * (1.0 + tol):
            return False
        if prev is not None:
            h = x - prev[0]
            if h > 0.0 and (abs(uu - prev[1]) > m * h * (1.0 + tol) + tolerances.ROUNDING * c
                            or abs(zz - prev[2]) > h * (1.0 + tol) + tolerances.ROUNDING * b):
                return False
        prev = (x, uu, zz)
    return True


def _face(g, half, s0, s_u, s_z):
    """
    Return a half path on the binding face at S0 (module docstring, 3).

    Tries the free coordinate bang-coast (fewest switchings), else combines
    the two extreme known motions of the face whose tangential displacement
    brackets the target. None when none does (then D is beyond the arc).
    """
    du, dz = half
    horizon = g.H
    if s0 == s_u:
        name, sign, normal, tangent = 'psi', math.copysign(1.0, du), (1.0, 0.0), (0.0, 1.0)
        top = g.u_top()
        if sign < 0.0:
            top = top.negated()
        level = _bang_coast(s0, abs(dz), 1.0, g.b)
        if level is not None:
            z = _knots(horizon, [(0.0, 0.0), (level, level)])
            z = z.negated() if dz < 0.0 else z
            if _admissible(g, s0, top, z):
                return s0, top, z, name
    elif s0 == s_z:
        name, sign, normal, tangent = 'phi2', math.copysign(1.0, dz), (0.0, 1.0), (1.0, 0.0)
        top = g.z_top()
        if sign < 0.0:
            top = top.negated()
        level = _bang_coast(s0, abs(du), g.M, g.b + g.c)
        if level is not None:
            u = _knots(horizon, [(0.0, 0.0), (level / g.M, level)])
            u = u.negated() if du < 0.0 else u
            if _admissible(g, s0, u, top):
                return s0, u, top, name
    else:
        name, sign, normal, tangent = ('phi1', math.copysign(1.0, du - dz), (1.0, -1.0),
                                       (1.0, 1.0))
    target_n = sign * (normal[0] * du + normal[1] * dz)
    target_t = tangent[0] * du + tangent[1] * dz
    below = above = None
    for u, z in _face_candidates(g):
        iu, iz = u.integral(s0), z.integral(s0)
        if sign * (normal[0] * iu + normal[1] * iz) < target_n - tolerances.FACE * (
                abs(target_n) + abs(iu) + abs(iz)):
            continue
        t = tangent[0] * iu + tangent[1] * iz
        if t <= target_t and (below is None or t > below[0]):
            below = (t, u, z)
        if t >= target_t and (above is None or t < above[0]):
            above = (t, u, z)
        if below is not None and above is not None:
            break
    if below is None or above is None:
        return None
    if above[0] == below[0]:
        return s0, below[1], below[2], name
    alpha = (target_t - below[0]) / (above[0] - below[0])
    return s0, _blend(below[1], above[1], alpha), _blend(below[2], above[2], alpha), name


def _face_candidates(g):
    """Known admissible half paths: the corners, then family members; and mirrors."""
    makers = [g.corner1, g.corner_w]
    if g.M >= 1.0:
        makers.append(g.corner2)
    for make in makers:
        u, z = make()
        yield u, z
        yield u.negated(), z.negated()
    for k in range(5):
        u, z = g.family(g.s_c * k / 4.0)
        yield u, z
        yield u.negated(), z.negated()


def _blend(f, g, alpha):
    """(1 - alpha) f + alpha g on the union of the knots."""
    xs = sorted(set(f.xs).union(g.xs))
    return _PL(xs, [(1.0 - alpha) * a + alpha * b for a, b in zip(_values(f, xs), _values(g, xs))])
