"""
The minimum time under the torque and the velocity limits, from any state (no ROS).

The one scalar planner of the package: the rest-to-rest plans outside R(M*)
(:mod:`velocity_limited`), the plans from a moving start (:mod:`moving_start`)
and the per-target fallback of the batch (:mod:`batch`, which shares this
module's geometry) all come from :func:`solve`.

In the dimensionless variables (2.6) write ``u = psi' = J phi1' + I2 phi2'``
and ``z = I2 phi2'``: then ``u' = M1`` and ``z' = M2`` (2.7), the torque
limits (2.10) are the box B = [-M, M] x [-1, 1] of rates and the velocity
limits (2.11) the parallelogram P = {|z| <= b = I2 a2, |u - z| <= c = J a1}
(phi1' = (u - z) / J). The start velocity v0 = (u0, z0) lies in P (zero
from rest); the target is reached at rest with the displacements
int u = D_u = Delta psi and int z = D_z = I2 Delta phi2.

The method (for every positive M: M < 1, M = 1 and M > 1):

1. Feasibility is monotone in T (arrive, then rest), so the minimum time is
   the least T whose reachable set of displacements R_T holds D. R_T is
   convex; the velocities a motion of duration T can have at time t form
   Q_T(t) = P & (v0 + t B) & ((T - t) B) (the straight line to any point of
   it is admissible, P being convex), a polygon whose edges have only the
   normals +-(1, 0), +-(0, 1), +-(1, -1) (psi, phi2, phi1). The support
   function of R_T in a direction n is at most the integral over t of the
   maximum of n.v on Q_T(t), with equality where the pointwise maximiser is
   a rate-admissible path.
2. Faces (proved). For each of the six normals the maximum over Q_T(t) is
   the minimum of a few lines in t (:func:`face_lines`), a rate-admissible
   path (the slopes are checked in its docstring), so the face value F_n(T)
   is exact, piecewise quadratic and non-decreasing in T. Every T with
   n.D > F_n(T) is too short: each face gives a lower bound, found on the
   exact quadratic pieces of F_n in a bracket, to rounding. In four of the
   six cones between consecutive normals the vertex of Q_T(t) is the
   intersection of the two support lines (:data:`VERTICES`) and is
   rate-admissible, so R_T has a corner there, whose displacement is a
   combination of two face values. The largest face bound T_f leaves D on a
   face; if D lies between the face's two end motions, their convex
   combination (admissible by convexity) reaches it in T_f, which is then
   the minimum time: proved, given that the combination reaches D, which
   the end check states (a plan that misses raises).
3. Arcs. In one pair of opposite cones the vertex slews too fast: between
   the psi and phi1 normals when M > 1 (z would follow u at rate M),
   between the phi2 and phi1 normals when M < 1 (u would follow z at
   rate 1). There R_T is cut off by an arc, and the face next to it ends
   at the arc's end. In such a cone (:class:`Arc`) the leading coordinate y
   (u for M > 1, z for M < 1) is, given the tracking one x, pointwise at
   its largest: y = min(G, x + c), G the leader's box profile,
   min(u0 + M t, M (T - t)) for M > 1 and min(z0 + t, T - t, b) for M < 1.
   This reduction is proved (the pointwise maximum is rate-admissible).
   What remains is one-dimensional: for the direction lambda in [0, 1] of
   the cone, maximise int min(G, x + c) - lambda x over paths x of rate
   r = min(M, 1) from x0 to 0, between the floor -d and the cap (d = b and
   the cap b for M > 1; d = b + c and the plateau b - c of g = G - c, above
   which u gains nothing, for M < 1). The optimal paths are taken from the
   maximum principle, and this family is derived, not proved: it rests on
   the costate argument that follows, and is checked against the linear
   program's support functions and minimum times in the tests. The costate
   rises at rate lambda where x > g, falls at rate 1 - lambda where x < g,
   vanishes on holds, and x follows its sign. The set {x < g} is one
   interval [t1, t2] (x - g is quasi-convex), so x falls and/or rises
   before t1, rises and/or falls inside, falls and/or rises after t2, with
   matching signs. Every such path is one of the cases of
   :meth:`Arc._solve_case`: a left turn ra (after a fall from x0 or a hold
   at -d, or none: rising at once, falling onto the cap, falling through
   the deficit), a peak or a hold at the cap, and the mirror cases on the
   right. The costate's zeros give two equations,
   lambda (t1 - ra) = (1 - lambda) (m1 - t1) and
   lambda (fb - t2) = (1 - lambda) (t2 - m2) (m1, m2 the ends of the top),
   linear in the crossings t1, t2, or sign conditions where a turn is
   pinned. The member of lambda gives the support value
   h_T(lambda) = Y - lambda X (X = int x, Y = int y); at lambda = 0 and 1
   it is the end of the faces next to the arc. If D lies beyond such an
   end, then by Lagrangian duality D is in R_T exactly when
   min over lambda of [h_T(lambda) + lambda D_x] >= D_y, and the least
   such T is where the member reaches D: Broyden's and Newton's methods on
   (lambda, T) solve it to rounding, with nested monotone roots (lambda
   inside, T outside) as the fallback should both fail.

From rest the reachable sets are symmetric in time, and the face profiles
on [0, T / 2] are the fixed profiles that :mod:`batch` integrates with
numpy (:func:`rest_profile`); its arc family is this family's members from
rest, parametrised by their turn (:func:`rest_member`).

The minimum-time stop (free final position) brakes along the straight line
from v0 to 0 in max(|u0| / M, |z0|): each coordinate alone needs that long,
and the line stays in P by convexity (proved).

Every function here is dimensionless; :mod:`moving_start` and
:mod:`velocity_limited` convert at the package's boundary. The module is
plain Python; make venv also compiles it with the C types of
minimum_time.pxd (Cython, :mod:`kernel`), and the compiled functions
replace these when they were built from this very source.
"""

import math

from twolink_reach_ros.core import kernel, tolerances

#: The six face normals in the (u, z) plane, in the order of their angles,
#: with the name of the coordinate that is critical on each.
FACES = (('psi', (1.0, 0.0)), ('phi2', (0.0, 1.0)), ('phi1', (-1.0, 1.0)),
         ('psi', (-1.0, 0.0)), ('phi2', (0.0, -1.0)), ('phi1', (1.0, -1.0)))

#: The vertex path of the cone between faces k and k + 1 (mod 6) as a
#: combination of their support profiles P_k, P_(k+1) (max of n.v over
#: Q_T(t)): ((u from P_k, u from P_(k+1)), (z from P_k, z from P_(k+1))).
#: E.g. cone 1 (phi2 and -phi1): z = max z = P1 and u = z - max(z - u) =
#: P1 - P2. Its displacement is the same combination of the face values.
VERTICES = (((1.0, 0.0), (0.0, 1.0)),       # psi and phi2: (U, Z)
            ((1.0, -1.0), (1.0, 0.0)),      # phi2 and -phi1
            ((0.0, -1.0), (1.0, -1.0)),     # -phi1 and -psi
            ((-1.0, 0.0), (0.0, -1.0)),     # -psi and -phi2
            ((-1.0, 1.0), (-1.0, 0.0)),     # -phi2 and phi1
            ((0.0, 1.0), (-1.0, 1.0)))      # phi1 and psi
# the same numbers flat, for the solver's loops (C-typed tuples in the kernel)
_NORMAL_U = tuple(n[0] for _, n in FACES)
_NORMAL_Z = tuple(n[1] for _, n in FACES)
_VERTEX = tuple(w for (ua, ub), (za, zb) in VERTICES for w in (ua, ub, za, zb))

_INF = math.inf
#: Whether this module runs compiled (kernel.py): its fixed arrays are then C
#: arrays, which need no list to start from.
_COMPILED = not __file__.endswith('.py')
# the tolerances the loops use, bound once (C doubles in the compiled kernel)
_NEWTON = tolerances.NEWTON
_TIME = tolerances.TIME
_FACE = tolerances.FACE
_SEGMENT = tolerances.SEGMENT
_SWITCH = tolerances.SWITCH
_ARC_CASE = tolerances.ARC_CASE
_FINITE_DIFFERENCE = tolerances.FINITE_DIFFERENCE


def double_integrator_time(v0, a, d):
    """
    Return the least time from (0, v0) to (d, 0) under |x''| <= a (bang-bang, one switching).

    Accelerate towards d (or brake, when braking at once overshoots d),
    then brake to rest at d: the peak velocity is sqrt(a |d| + v0^2 / 2).
    """
    braking = v0 * abs(v0) / (2.0 * a)
    sign = 1.0 if d >= braking else -1.0
    square = sign * a * d + 0.5 * v0 * v0
    peak = sign * math.sqrt(square) if square > 0.0 else 0.0
    time = (2.0 * peak - v0) * sign / a
    return time if time > 0.0 else 0.0


# ---------------------------------------------------------------------------
# Faces: the maximum of n.v over Q_T(t) as the lower envelope of lines


def face_lines(face, m, b, c, u0, z0):
    """
    Return the lines (a, s, tau) = a + tau T + s t whose minimum is max n.v on Q_T(t).

    ``face`` 0: u (psi), 1: z (phi2), 2: z - u (-phi1), for the start
    (u0, z0); the opposite normals are these with (-u0, -z0). With
    uH = min(u0 + M t, M (T - t)), zH = min(b, z0 + t, T - t) and zL the
    like lower bound: max u = min(uH, zH + c), max z = min(zH, uH + c),
    max (z - u) = min(c, zH - uL). The first two are rate-admissible
    (slopes within M and 1 where they bind, as z0 - u0 + c >= 0 and
    c > 0), and so is the third, a difference of admissible bounds.
    """
    if face == 0:
        return ((u0, m, 0.0), (0.0, -m, m), (b + c, 0.0, 0.0), (z0 + c, 1.0, 0.0),
                (c, -1.0, 1.0))
    if face == 1:
        return ((z0, 1.0, 0.0), (0.0, -1.0, 1.0), (b, 0.0, 0.0), (u0 + c, m, 0.0),
                (c, -m, m))
    # zH - uL = min(b, z0 + t, T - t) + min(M t - u0, M (T - t))
    return ((c, 0.0, 0.0), (b - u0, m, 0.0), (z0 - u0, m + 1.0, 0.0),
            (-u0, m - 1.0, 1.0), (b, -m, m), (z0, 1.0 - m, m), (0.0, -1.0 - m, 1.0 + m))


def rest_profile(face, m, b, c):
    """
    Return the lines (a, s) of face 0, 1 or 2 from rest on the first half [0, T / 2].

    From rest Q_T(t) is symmetric about T / 2, and the lines that carry T
    (those of the return to rest) do not bind before T / 2: the profile on
    the first half is the minimum of the others, a fixed concave function of
    t alone (:mod:`batch` integrates it with numpy).
    """
    return tuple((a, s) for a, s, tau in face_lines(face, m, b, c, 0.0, 0.0) if tau == 0.0)


class Face:
    """
    One face of FACES for one start: the lines of its support profile at any T.

    The lines are kept in the order of decreasing slope, so that the lower
    envelope at a given T is a monotone hull built in one pass.
    """

    def __init__(self, f, m, b, c, u0, z0):
        self._set(f, m, b, c, u0, z0)

    def _set(self, f, m, b, c, u0, z0):
        """Set the lines of face ``f`` for the start (u0, z0) (the constructor's work)."""
        self.n = 0
        self.first = self.second = 0.0
        if not _COMPILED:                       # (C arrays need no lists)
            self.ss = [0.0] * 7
            self.aa = [0.0] * 7
            self.tt = [0.0] * 7
        sign = 1.0
        if f >= 3:
            f -= 3
            sign = -1.0
        u0 *= sign
        z0 *= sign
        # the lines of face_lines(f, ...), each put in the order of decreasing slope
        if f == 0:
            self._put(u0, m, 0.0)
            self._put(0.0, -m, m)
            self._put(b + c, 0.0, 0.0)
            self._put(z0 + c, 1.0, 0.0)
            self._put(c, -1.0, 1.0)
        elif f == 1:
            self._put(z0, 1.0, 0.0)
            self._put(0.0, -1.0, 1.0)
            self._put(b, 0.0, 0.0)
            self._put(u0 + c, m, 0.0)
            self._put(c, -m, m)
        else:
            self._put(c, 0.0, 0.0)
            self._put(b - u0, m, 0.0)
            self._put(z0 - u0, m + 1.0, 0.0)
            self._put(-u0, m - 1.0, 1.0)
            self._put(b, -m, m)
            self._put(z0, 1.0 - m, m)
            self._put(0.0, -1.0 - m, 1.0 + m)

    def _put(self, a, s, tau):
        """Insert the line a + tau T + s t after the lines of larger or equal slope."""
        i = self.n
        while i > 0 and self.ss[i - 1] < s:
            self.ss[i] = self.ss[i - 1]
            self.aa[i] = self.aa[i - 1]
            self.tt[i] = self.tt[i - 1]
            i -= 1
        self.ss[i] = s
        self.aa[i] = a
        self.tt[i] = tau
        self.n += 1

    def _hull(self, horizon, hs, ha, ht, hx, hd):
        """
        Fill the lower envelope of the lines at T; return its number of lines.

        In the order of decreasing slope each line takes over from the last
        (the minimum of lines is concave): ``hs`` its slopes, ``ha`` its
        values at t = 0, ``ht`` the coefficients of T, ``hx`` where each
        takes over (the first from -inf) and ``hd`` the derivatives of those
        instants in T.
        """
        k = 0
        for i in range(self.n):
            s = self.ss[i]
            tau = self.tt[i]
            value = self.aa[i] + tau * horizon
            if k > 0 and hs[k - 1] == s:
                if value >= ha[k - 1]:
                    continue                    # same slope, not lower
                k -= 1
            start = -_INF
            rate = 0.0
            while k > 0:
                gap = hs[k - 1] - s
                start = (value - ha[k - 1]) / gap
                if start <= hx[k - 1]:
                    k -= 1
                    start = -_INF
                else:
                    rate = (tau - ht[k - 1]) / gap
                    break
            hs[k] = s
            ha[k] = value
            ht[k] = tau
            hx[k] = start
            hd[k] = rate
            k += 1
        return k

    def value(self, horizon):
        """
        Return F(T) = int_0^T of the profile and its first two derivatives in T.

        The line that binds at t = T is zero there (Q_T(T) = {0}), so dF/dT
        is the sum of tau over the time each line binds; within one
        structure of the envelope F is quadratic in T.
        """
        total = self.area(horizon)
        return total, self.first, self.second

    def area(self, horizon):
        """Return F(T) (value's first number; the derivatives are kept in first, second)."""
        if not _COMPILED:                       # (C arrays need no lists)
            hs = [0.0] * 7
            ha = [0.0] * 7
            ht = [0.0] * 7
            hx = [0.0] * 7
            hd = [0.0] * 7
        count = self._hull(horizon, hs, ha, ht, hx, hd)
        total = first = second = 0.0
        for i in range(count):
            low = hx[i]
            d_low = hd[i]
            if low <= 0.0:
                low = 0.0
                d_low = 0.0
            if i + 1 < count and hx[i + 1] < horizon:
                high = hx[i + 1]
                d_high = hd[i + 1]
            else:
                high = horizon
                d_high = 1.0
            if high > low:
                # the value at the middle times the length: no cancellation of
                # squares of T (a far target has T ~ 1e9)
                total += (ha[i] + hs[i] * (0.5 * (low + high))) * (high - low)
                tau = ht[i]
                first += tau * (high - low)
                second += tau * (d_high - d_low)
        self.first = first
        self.second = second
        return total

    def profile(self, horizon, path):
        """Fill ``path`` with the support profile at T as a scalar rate function (u' only)."""
        if not _COMPILED:                       # (C arrays need no lists)
            hs = [0.0] * 7
            ha = [0.0] * 7
            ht = [0.0] * 7
            hx = [0.0] * 7
            hd = [0.0] * 7
        count = self._hull(horizon, hs, ha, ht, hx, hd)
        path.n = 0
        last = 0.0
        for i in range(count):
            high = hx[i + 1] if i + 1 < count else horizon
            if high > horizon:
                high = horizon
            if high > last:
                path.append(high, hs[i], 0.0)
                last = high
        if path.n == 0:
            path.append(horizon, 0.0, 0.0)
        path.breaks[path.n] = horizon

    def bound(self, target, t_low, scale):
        """
        Return the least T >= t_low with F(T) >= target (F non-decreasing), to rounding.

        Steps solve the quadratic of the current piece of F (exact while the
        envelope keeps its structure), kept in a bracket.
        """
        value = self.area(t_low)
        first = self.first
        second = self.second
        tol = _NEWTON * scale
        if value >= target - tol:
            return t_low
        low = t = t_low
        high = _INF
        for _ in range(100):
            rest = target - value
            disc = first * first + 2.0 * second * rest
            if disc >= 0.0 and first + math.sqrt(disc) > 0.0:
                guess = t + 2.0 * rest / (first + math.sqrt(disc))
            elif first > 0.0:
                guess = t + rest / first
            else:
                guess = _INF
            if not low < guess < high:
                guess = 0.5 * (low + high) if high < _INF else 2.0 * t + 1.0
            t = guess
            value = self.area(t)
            first = self.first
            second = self.second
            if abs(value - target) <= tol:
                return t
            if value < target:
                low = t
            else:
                high = t
            if high < _INF and high - low <= _TIME * high:
                return high
        raise RuntimeError(f'minimum_time: no face bound (target={target}, T={t})')


def _face(f, m, b, c, u0, z0):
    """Return Face(f, m, b, c, u0, z0); in the kernel without a Python call (no boxing)."""
    face = Face.__new__(Face)
    face._set(f, m, b, c, u0, z0)
    return face


def face_value(f, m, b, c, u0, z0, horizon):
    """Return F_f(T) = int_0^T max over Q_T(t) of n.v for face f of FACES."""
    return Face(f, m, b, c, u0, z0).area(horizon)


def vertex_displacement(m, b, c, u0, z0, cone, horizon):
    """Return int (u, z) of the vertex path of ``cone`` (VERTICES) at T: two face values."""
    (ua, ub), (za, zb) = VERTICES[cone]
    fa = face_value(cone, m, b, c, u0, z0, horizon)
    fb = face_value((cone + 1) % 6, m, b, c, u0, z0, horizon)
    return ua * fa + ub * fb, za * fa + zb * fb


def cone_is_arc(m, cone):
    """Return whether the cone between normals (cone, cone + 1) is cut off by an arc."""
    if m > 1.0:
        return cone == 5 or cone == 2       # between phi1 and psi, and its opposite
    if m < 1.0:
        return cone == 1 or cone == 4       # between phi2 and -phi1, and its opposite
    return False


# ---------------------------------------------------------------------------
# Piecewise-linear functions as knots (ts, vs), and paths in rate form:
# breaks 0 = t_0 < ... < t_n = T with the rates (u', z') on each interval.


def _resample(ts, vs, grid):
    """Return the values of the PL function (ts, vs) at the sorted ``grid`` (clamped)."""
    out = []
    i = 0
    first, last = ts[0], ts[-1]
    top = len(ts) - 2
    for t in grid:
        if t <= first:
            out.append(vs[0])
        elif t >= last:
            out.append(vs[-1])
        else:
            while i < top and ts[i + 1] < t:
                i += 1
            t0, t1 = ts[i], ts[i + 1]
            out.append(vs[i] + (vs[i + 1] - vs[i]) * (t - t0) / (t1 - t0) if t1 > t0
                       else vs[i + 1])
    return out


def _integral(ts, vs, n):
    """Return the exact integral of the PL function of n knots (trapezoids)."""
    total = 0.0
    for i in range(n - 1):
        total += (vs[i] + vs[i + 1]) * (ts[i + 1] - ts[i])
    return 0.5 * total


def _knot_integral(ts, vs):
    """Return the exact integral of the PL function of the knot lists (ts, vs)."""
    total = 0.0
    for i in range(len(ts) - 1):
        total += (vs[i] + vs[i + 1]) * (ts[i + 1] - ts[i])
    return 0.5 * total


def _partial_integral(ts, vs, n, low, high):
    """Return the exact integral of the PL function of n knots over [low, high]."""
    total = 0.0
    for i in range(n - 1):
        t0 = ts[i]
        t1 = ts[i + 1]
        if t1 <= low or t0 >= high or t1 <= t0:
            continue
        a = t0 if t0 > low else low
        e = t1 if t1 < high else high
        total += (vs[i] + (vs[i + 1] - vs[i]) / (t1 - t0) * (0.5 * (a + e) - t0)) * (e - a)
    return total


class Path:
    """
    A velocity path in rate form: breaks 0 = t_0 < ... < t_n = T, (u', z') on each interval.

    Fixed arrays of CAPACITY intervals (a face's profile has at most 7, an
    arc member's 13, a combination the sum of its parts'); the velocities
    themselves follow from the start's.
    """

    def __init__(self):
        self.n = 0
        if not _COMPILED:                       # (C arrays need no lists)
            self.breaks = [0.0] * 65
            self.ru = [0.0] * 64
            self.rz = [0.0] * 64

    def append(self, end, rate_u, rate_z):
        """Append the interval from the last break to ``end`` with these rates."""
        if self.n >= CAPACITY:
            raise RuntimeError('minimum_time: a path of more than 64 intervals')
        self.ru[self.n] = rate_u
        self.rz[self.n] = rate_z
        self.n += 1
        self.breaks[self.n] = end

    def lists(self):
        """Return (breaks, u' rates, z' rates) as lists."""
        n = self.n
        return ([self.breaks[i] for i in range(n + 1)], [self.ru[i] for i in range(n)],
                [self.rz[i] for i in range(n)])

    def negate(self):
        for i in range(self.n):
            self.ru[i] = -self.ru[i]
            self.rz[i] = -self.rz[i]


#: The most intervals of a Path.
CAPACITY = 64


def _path_of(breaks, rates_u, rates_z):
    """Return the Path of the lists (breaks, u' rates, z' rates)."""
    path = Path()
    for i in range(len(rates_u)):
        path.append(breaks[i + 1], rates_u[i], rates_z[i])
    return path


def _combine(parts, horizon, out):
    """
    Fill ``out`` with a weighted sum of paths, on the union of their breaks.

    ``parts``: at most four (path, w_uu, w_uz, w_zu, w_zz) of the same
    horizon: on each interval u' = sum of w_uu u'_k + w_uz z'_k and z' = sum
    of w_zu u'_k + w_zz z'_k over the parts (a scalar profile has its rate
    in u').
    """
    count = len(parts)
    if not 0 < count <= 4:
        raise RuntimeError(f'minimum_time: {count} parts to combine (1 to 4)')
    at = [0, 0, 0, 0]
    if not _COMPILED:                       # (C arrays need no lists)
        weights = [0.0] * 16
    for k in range(count):
        path, weights[4 * k], weights[4 * k + 1], weights[4 * k + 2], weights[4 * k + 3] = (
            parts[k])
    p0 = parts[0][0]
    p1 = parts[1][0] if count > 1 else p0
    p2 = parts[2][0] if count > 2 else p0
    p3 = parts[3][0] if count > 3 else p0
    out.n = 0
    while True:
        # the next break of any part, and the rates of each part up to it
        end = _INF
        ru = rz = 0.0
        for k in range(count):
            path = p0 if k == 0 else (p1 if k == 1 else (p2 if k == 2 else p3))
            i = at[k]
            if i < path.n:
                if path.breaks[i + 1] < end:
                    end = path.breaks[i + 1]
                a = path.ru[i]
                e = path.rz[i]
                ru += weights[4 * k] * a + weights[4 * k + 1] * e
                rz += weights[4 * k + 2] * a + weights[4 * k + 3] * e
        if end == _INF:
            break
        out.append(end, ru, rz)
        for k in range(count):
            path = p0 if k == 0 else (p1 if k == 1 else (p2 if k == 2 else p3))
            if at[k] < path.n and path.breaks[at[k] + 1] <= end:
                at[k] += 1
    out.breaks[out.n] = horizon


def _blend(first, second, alpha):
    """Return (1 - alpha) first + alpha second of two paths: admissible by convexity."""
    out = Path()
    beta = 1.0 - alpha
    _combine([(first, beta, 0.0, 0.0, beta), (second, alpha, 0.0, 0.0, alpha)],
             first.breaks[first.n], out)
    return out


def controls(path, m, scale):
    """
    Return the segment bounds and (M1, M2) = (u', z') of a path (lists or a Path), merged.

    ``path``: (breaks, u' rates, z' rates) or a Path. An interval shorter
    than rounding (tolerances.SEGMENT of T) joins a neighbour with their
    average rate: the velocity change is kept, and the displacement
    changes by |dv_a h_b - dv_b h_a| / 2, which must stay within
    tolerances.SEGMENT of ``scale`` (the motion's reach: |D| + v T); else it
    stays a segment of its own (a very long motion keeps the short segments
    of its start and end). Equal neighbours (within tolerances.SWITCH) are
    one segment; rates are clipped to the box. The bounds are the path's
    own breaks.
    """
    if not isinstance(path, Path):
        path = _path_of(path[0], path[1], path[2])
    return _controls(path, m, scale)


def _controls(path, m, scale):
    """Return controls(path, m, scale) of a Path."""
    count = path.n
    horizon = path.breaks[count]
    eps = _SEGMENT * horizon
    tol = _SEGMENT * scale
    if not _COMPILED:                       # (C arrays need no lists)
        ends = [0.0] * 64                   # each interval's end, velocity changes
        changes_u = [0.0] * 64
        changes_z = [0.0] * 64
        kept = [False] * 64
    n = 0
    short = False
    for i in range(count):
        h = path.breaks[i + 1] - path.breaks[i]
        if h > 0.0:
            ends[n] = path.breaks[i + 1]
            changes_u[n] = path.ru[i] * h
            changes_z[n] = path.rz[i] * h
            kept[n] = False
            n += 1
            if h < eps:
                short = True
    while short and n > 1:
        # the shortest interval not kept joins the neighbour it disturbs least
        j = -1
        shortest = eps
        previous = 0.0
        for i in range(n):
            h = ends[i] - previous
            previous = ends[i]
            if h < shortest and not kept[i]:
                j = i
                shortest = h
        if j < 0:
            break
        best = -1
        least = tol
        for k in range(j - 1, j + 2, 2):
            if 0 <= k < n:
                h = ends[k] - (ends[k - 1] if k > 0 else 0.0)
                error = 0.5 * max(abs(changes_u[j] * h - changes_u[k] * shortest),
                                  abs(changes_z[j] * h - changes_z[k] * shortest))
                if error <= least:
                    best = k
                    least = error
        if best < 0:
            kept[j] = True
            continue
        low = j if j < best else best
        changes_u[low] += changes_u[low + 1]
        changes_z[low] += changes_z[low + 1]
        ends[low] = ends[low + 1]
        kept[low] = False
        for i in range(low + 1, n - 1):
            ends[i] = ends[i + 1]
            changes_u[i] = changes_u[i + 1]
            changes_z[i] = changes_z[i + 1]
            kept[i] = kept[i + 1]
        n -= 1
    switch_u = _SWITCH * m
    bounds = [0.0]
    out = []
    start = 0.0
    m1 = m2 = last1 = last2 = 0.0
    for i in range(n):
        end = ends[i]
        h = end - start
        start = end
        m1 = changes_u[i] / h
        m2 = changes_z[i] / h
        m1 = m if m1 > m else (-m if m1 < -m else m1)
        m2 = 1.0 if m2 > 1.0 else (-1.0 if m2 < -1.0 else m2)
        if out and abs(m1 - last1) <= switch_u and abs(m2 - last2) <= _SWITCH:
            bounds[len(bounds) - 1] = end
            continue
        out.append((m1, m2))
        bounds.append(end)
        last1 = m1
        last2 = m2
    bounds[len(bounds) - 1] = horizon
    return bounds, out


def end_state(u0, z0, bounds, rates):
    """Return (int u, int z, u(T), z(T)) of the rates from (u0, z0), exactly per segment."""
    u = u0
    z = z0
    x = y = 0.0
    for i in range(len(rates)):
        a, e = rates[i]
        h = bounds[i + 1] - bounds[i]
        x += (u + 0.5 * a * h) * h
        y += (z + 0.5 * e * h) * h
        u += a * h
        z += e * h
    return x, y, u, z


# ---------------------------------------------------------------------------
# Arcs: the family of extremal paths in the cut-off cones (module docstring, 3)

# the turns of a member: left V falls and turns, H holds at -depth first, S
# rises from the start, D (M < 1) falls onto the cap, F falls through the
# deficit into the right turn; right V, H, E falls to rest at T, U (M < 1)
# rises from the cap, R rises through the deficit to rest at T; top P a
# peak, C held at the cap, N none (F and R)
_V, _H, _S, _D, _F = 0, 1, 2, 3, 4
_E, _U, _R = 2, 3, 4
_P, _C, _N = 0, 1, 2

#: The cases of Arc._solve_case (left, right, top), in the order they are tried.
ARC_CASES = (tuple((left, right, top) for top in (_P, _C)
                   for left in (_V, _H, _S) + ((_D,) if top == _C else ())
                   for right in (_V, _H, _E) + ((_U,) if top == _C else ()))
             + tuple((_F, right, _N) for right in (_V, _H, _E))
             + tuple((left, _R, _N) for left in (_V, _H, _S)))
_CASE_LEFT = tuple(case[0] for case in ARC_CASES)
_CASE_RIGHT = tuple(case[1] for case in ARC_CASES)
_CASE_TOP = tuple(case[2] for case in ARC_CASES)
_CASE_COUNT = len(ARC_CASES)


class Member:
    """
    One path of the arc family: its case, turns, crossings and displacements.

    ``case`` indexes ARC_CASES (-1: the lowest path, no deficit); ``ra``,
    ``fb`` the left and right turns, ``pa``, ``pb`` the lines of the rise
    and the fall, ``t1``, ``t2`` the crossings of g, ``m1``, ``m2`` the
    ends of the top; ``X`` = int x and ``Y`` = int y.
    """

    def __init__(self, lam, horizon, case):
        self.lam = lam
        self.T = horizon
        self.case = case
        self.ra = self.fb = self.pa = self.pb = 0.0
        self.t1 = self.t2 = self.m1 = self.m2 = 0.0
        self.X = self.Y = 0.0

    @property
    def has_top(self):
        """Return whether the member has a peak or a hold at the cap (not the lowest path)."""
        return self.case >= 0 and _CASE_TOP[self.case] != _N


class Arc:
    """
    The arc family of the cone A+ (next to +psi when M > 1, to +phi2 when M < 1).

    The tracker x (z when M > 1, u when M < 1) moves at rate r = min(M, 1)
    between the floor -depth and the cap; the leader y = min(G, x + c)
    follows it, G its box profile; g = G - c (module docstring, 3). The
    opposite cone A- is this one for the start (-u0, -z0), negated.
    """

    def __init__(self, m, b, c, u0, z0):
        self.m = m
        self.b = b
        self.c = c
        if m > 1.0:
            # x = z (phi2 tracks), y = u; G = min(u0 + M t, M (T - t))
            self.r, self.sg, self.x0, self.y0 = 1.0, m, z0, u0
            self.depth, self.cap = b, b
        else:
            # x = u (psi tracks), y = z; G = min(z0 + t, T - t, b); the cap is
            # the plateau of g, above which u gains nothing (singular arc)
            self.r, self.sg, self.x0, self.y0 = m, 1.0, u0, z0
            self.depth, self.cap = b + c, b - c
        self.g0 = self.y0 - c
        self.k = self.sg - self.r
        self.tracker_is_z = m > 1.0
        self.plateau = m < 1.0                 # g = min(z0 + t, T - t, b) - c
        self.hint = -1
        # the leader's knots at the last T, and the solved case (scratch)
        if not _COMPILED:                       # (C arrays need no lists)
            self.gt = [0.0] * 4
            self.gv = [0.0] * 4
        self.gn = 0
        self.rise_end = self.fall_start = 0.0
        self.s_ra = self.s_fb = self.s_pa = self.s_pb = self.s_t1 = self.s_t2 = 0.0

    def _leader(self, horizon):
        """Set the knots of G on [0, T] and the ends of g's rising and falling sides."""
        m = self.m
        y0 = self.y0
        if m > 1.0:
            tp = (m * horizon - y0) / (2.0 * m)
            tp = 0.0 if tp < 0.0 else (horizon if tp > horizon else tp)
            self.gt[0] = 0.0
            self.gt[1] = tp
            self.gt[2] = horizon
            self.gv[0] = y0
            self.gv[1] = y0 + m * tp
            self.gv[2] = 0.0
            self.gn = 3
            self.rise_end = self.fall_start = tp
            return
        b = self.b
        half = 0.5 * (horizon - y0)
        q1 = b - y0 if b - y0 < half else half
        q2 = horizon - b if horizon - b > half else half
        q1 = 0.0 if q1 < 0.0 else (horizon if q1 > horizon else q1)
        q2 = q1 if q2 < q1 else (horizon if q2 > horizon else q2)
        self.gt[0] = 0.0
        self.gt[1] = q1
        self.gt[2] = q2
        self.gt[3] = horizon
        self.gv[0] = y0
        self.gv[1] = y0 + q1
        self.gv[2] = horizon - q2
        self.gv[3] = 0.0
        self.gn = 4
        self.rise_end = q1
        self.fall_start = q2

    def leader(self, horizon):
        """Return the knots (ts, vs) of G on [0, T] and the ends of g's rising, falling sides."""
        self._leader(horizon)
        n = self.gn
        return ([self.gt[i] for i in range(n)], [self.gv[i] for i in range(n)],
                self.rise_end, self.fall_start)

    def lowest(self, horizon):
        """Return the knots of the lowest tracker path x_L = max(x0 - r t, -depth, -r (T - t))."""
        r, depth, x0 = self.r, self.depth, self.x0
        ts, vs = [0.0], [x0]
        th = (x0 + depth) / r
        th2 = horizon - depth / r
        meet = 0.5 * (horizon + x0 / r)            # x0 - r t = -r (T - t)
        if th < th2:
            ts += [th, th2]
            vs += [-depth, -depth]
        elif 0.0 < meet < horizon:
            ts.append(meet)
            vs.append(x0 - r * meet)
        ts.append(horizon)
        vs.append(0.0)
        return ts, vs

    def _solve_case(self, left, right, top, lam, horizon):
        """
        Solve one case from its costate equations into the scratch; return False if singular.

        The rising line x = P_a + r t leaves the left turn ra and meets g's
        rising side at t1; the falling line x = P_b - r t meets g's falling
        side at t2 and enters the right turn fb (the turns as above
        ARC_CASES). The unknowns are the crossings: P_a = g0 + k t1 and
        P_b = q - k t2 (q = sg T - c), so that every turn is affine in
        (t1, t2) with coefficients of order one however close M is to 1.
        """
        r = self.r
        k = self.k
        c = self.c
        g0 = self.g0
        depth = self.depth
        cap = self.cap
        x0 = self.x0
        sg = self.sg
        mu = 1.0 - lam
        q = sg * horizon - c
        if top == _N:
            if left == _F:
                # the lowest path x_L, the deficit on its fall
                if right == _V:
                    self.s_fb = 0.5 * (x0 + r * horizon) / r
                elif right == _H:
                    self.s_fb = (x0 + depth) / r
                else:
                    self.s_fb = horizon
                self.s_ra = 0.0
                self.s_pa = self.s_pb = x0
                self.s_t1 = (x0 - g0) / (sg + r)
                self.s_t2 = (q - x0) / k
                return True
            # the lowest path x_L, the deficit on its final rise
            if left == _V:
                self.s_ra = 0.5 * (x0 + r * horizon) / r
            elif left == _H:
                self.s_ra = horizon - depth / r
            else:
                self.s_ra = 0.0
            self.s_fb = horizon
            self.s_pa = -r * horizon
            self.s_pb = r * horizon
            self.s_t1 = (self.s_pa - g0) / k
            self.s_t2 = horizon - c / (sg + r)
            return True
        # left turn ra = a0 + a1 t1, right turn fb = b0 + b2 t2
        a0 = a1 = b0 = b2 = 0.0
        if left == _V:
            a0 = (x0 - g0) / (2.0 * r)                          # P_a = x0 - 2 r ra
            a1 = -k / (2.0 * r)
        elif left == _H:
            a0 = (-depth - g0) / r                              # P_a = -depth - r ra
            a1 = -k / r
        if right == _V:
            b0 = (q + r * horizon) / (2.0 * r)                  # P_b = 2 r fb - r T
            b2 = -k / (2.0 * r)
        elif right == _H:
            b0 = (q + depth) / r                                # P_b = r fb - depth
            b2 = -k / r
        t1 = t2 = 0.0
        known1 = known2 = False
        if left == _S:
            t1 = (x0 - g0) / k
            known1 = True
        elif left == _D:
            t1 = (x0 - cap) / r                                 # onto the cap: t1 = m1
            known1 = True
        if right == _E:
            t2 = (q - r * horizon) / k
            known2 = True
        elif right == _U:
            t2 = horizon + cap / r                              # from the cap: t2 = m2
            known2 = True
        if top == _C:
            # E1: t1 - lam ra - mu m1 = 0, m1 = (cap - P_a) / r; E2 likewise
            if not known1:
                c0 = (cap - g0) / r
                c1 = -k / r
                t1 = (lam * a0 + mu * c0) / (1.0 - lam * a1 - mu * c1)
            if not known2:
                d0 = (q - cap) / r
                d2 = -k / r
                t2 = (lam * b0 + mu * d0) / (1.0 - lam * b2 - mu * d2)
        else:
            # peak tm = (P_b - P_a) / (2 r)
            if left == _S:
                pa0, pa1 = x0, 0.0
            else:
                pa0, pa1 = g0, k
            if right == _E:
                pb0, pb2 = r * horizon, 0.0
            else:
                pb0, pb2 = q, -k
            mid = (pb0 - pa0) / (2.0 * r)
            if not known1 and not known2:
                e11 = 1.0 - lam * a1 + mu * pa1 / (2.0 * r)
                e12 = -mu * pb2 / (2.0 * r)
                e21 = -mu * pa1 / (2.0 * r)
                e22 = lam * b2 - 1.0 + mu * pb2 / (2.0 * r)
                f1 = lam * a0 + mu * mid
                f2 = -lam * b0 - mu * mid
                det = e11 * e22 - e12 * e21
                if det == 0.0:
                    return False
                t1 = (f1 * e22 - e12 * f2) / det
                t2 = (e11 * f2 - e21 * f1) / det
            elif not known1:
                # E1 with t2 fixed: t1 - lam ra - mu tm = 0
                tm_rest = mid + pb2 * t2 / (2.0 * r)
                t1 = (lam * a0 + mu * tm_rest) / (1.0 - lam * a1 + mu * pa1 / (2.0 * r))
            elif not known2:
                # E2 with t1 fixed: lam fb - t2 + mu tm = 0
                tm_rest = mid - pa1 * t1 / (2.0 * r)
                t2 = (lam * b0 + mu * tm_rest) / (1.0 - lam * b2 - mu * pb2 / (2.0 * r))
        if left == _S or left == _D:
            self.s_ra = 0.0
            self.s_pa = x0
        else:
            self.s_ra = a0 + a1 * t1
            self.s_pa = g0 + k * t1
        if right == _E or right == _U:
            self.s_fb = horizon
            self.s_pb = r * horizon
        else:
            self.s_fb = b0 + b2 * t2
            self.s_pb = q - k * t2
        self.s_t1 = t1
        self.s_t2 = t2
        return True

    def _check(self, case, lam, horizon):
        """
        Return the member of the solved case if it meets every condition of its case, or None.

        The conditions: the turns in their ranges (a fall reaches -depth only
        after th, a hold ends at th2 at the latest), the order
        ra <= t1 <= m1 <= m2 <= t2 <= fb, the crossings t1 on the rising
        and t2 on the falling side of g (or on its plateau for F, R, D, U),
        and the costate's sign where a turn is pinned (S, E, F, R).
        """
        left = _CASE_LEFT[case]
        right = _CASE_RIGHT[case]
        top = _CASE_TOP[case]
        ra = self.s_ra
        fb = self.s_fb
        pa = self.s_pa
        pb = self.s_pb
        t1 = self.s_t1
        t2 = self.s_t2
        r = self.r
        depth = self.depth
        cap = self.cap
        x0 = self.x0
        rise_end = self.rise_end
        fall_start = self.fall_start
        eps = _ARC_CASE * (horizon + (x0 + depth) / r)
        if not (-eps <= ra <= fb + eps and fb <= horizon + eps):
            return None
        th = (x0 + depth) / r
        if left == _V and ra > th + eps or left == _H and ra < th - eps:
            return None
        th2 = horizon - depth / r
        if right == _V and fb < th2 - eps or right == _H and fb > th2 + eps:
            return None
        # crossings found by dividing by k = sg - r carry rounding times sg / k
        loose = eps * (1.0 + self.sg / self.k)
        mu = 1.0 - lam
        on_plateau0 = left == _D
        on_plateau1 = right == _U
        slack0 = loose if left == _S or right == _R else eps
        slack1 = loose if right == _E or left == _F else eps
        if top == _N:
            if left == _F:
                if right == _E and abs(x0 - r * horizon) > eps * r:
                    return None
                if self.plateau and t1 > rise_end:
                    # still above g at its plateau: enters where x = b - c
                    t1 = (x0 - cap) / r
                    on_plateau0 = True
                if right != _E and mu * (t2 - t1) > lam * (fb - t2) + loose:
                    return None                # p(t1) <= 0: no rise before fb
                m1 = m2 = t1
            else:
                if left == _S and abs(x0 + r * horizon) > eps * r:
                    return None
                if self.plateau and t2 < fall_start:
                    # above g's plateau before it ends: leaves where x = b - c
                    t2 = horizon + cap / r
                    on_plateau1 = True
                if left != _S and mu * (t2 - t1) > lam * (t1 - ra) + loose:
                    return None                # p(t2) >= 0: no fall after ra
                m1 = m2 = t2
            if on_plateau0 and not rise_end - eps <= t1 <= fall_start + eps:
                return None
            if on_plateau1 and not rise_end - eps <= t2 <= fall_start + eps:
                return None
        elif top == _P:
            if 0.5 * (pa + pb) > cap + eps * r:
                return None
            m1 = m2 = (pb - pa) / (2.0 * r)
        else:
            m1 = (x0 - cap) / r if left == _D else (cap - pa) / r
            m2 = horizon + cap / r if right == _U else (pb - cap) / r
            if left == _D and (x0 <= cap or m1 < rise_end - eps):
                return None                    # x0 above the cap, onto it on the plateau
            if right == _U and (cap >= 0.0 or m2 > fall_start + eps):
                return None                    # from the cap below 0, on the plateau
            if m1 > m2 + eps:
                return None
        if top != _N:
            if left == _S and lam * t1 - mu * (m1 - t1) > slack0:
                return None                    # the costate at 0 would be < 0
            if right == _E and lam * (horizon - t2) - mu * (t2 - m2) > slack1:
                return None
        if not (ra - slack0 <= t1 <= m1 + slack0 and m2 - slack1 <= t2 <= fb + slack1
                and (on_plateau0 or t1 <= rise_end + slack0)
                and (on_plateau1 or t2 >= fall_start - slack1)):
            return None
        member = Member(lam, horizon, case)
        ra = 0.0 if ra < 0.0 else ra
        ra = fb if ra > fb else ra
        fb = horizon if fb > horizon else fb
        member.ra = ra
        member.fb = fb
        member.pa = pa
        member.pb = pb
        t1 = ra if t1 < ra else t1
        member.t1 = m1 if t1 > m1 else t1
        t2 = fb if t2 > fb else t2
        member.t2 = m2 if t2 < m2 else t2
        member.m1 = m1
        member.m2 = m2
        return member

    def member(self, lam, horizon):
        """
        Return the optimal path of the one-dimensional problem for ``lam`` (a Member).

        Tries the cases of ARC_CASES, the last successful one first.
        """
        self._leader(horizon)
        hint = self.hint
        if hint >= 0 and self._solve_case(_CASE_LEFT[hint], _CASE_RIGHT[hint],
                                          _CASE_TOP[hint], lam, horizon):
            found = self._check(hint, lam, horizon)
            if found is not None:
                self._finish(found)
                return found
        for case in range(_CASE_COUNT):
            if case == hint:
                continue
            if not self._solve_case(_CASE_LEFT[case], _CASE_RIGHT[case], _CASE_TOP[case],
                                    lam, horizon):
                continue
            found = self._check(case, lam, horizon)
            if found is not None:
                self.hint = case
                self._finish(found)
                return found
        return self._fallback(lam, horizon)

    def _fallback(self, lam, horizon):
        """Return the lowest path when no deficit is possible (g <= x_L everywhere)."""
        ts, vs = self.lowest(horizon)
        ts_g, vs_g, _, _ = self.leader(horizon)
        c = self.c
        g = [v - c for v in _resample(ts_g, vs_g, ts)]
        x_low = _resample(ts, vs, ts_g)
        slack = _ARC_CASE * (self.depth + c + horizon)
        if any(a > e + slack for a, e in zip(g, vs)) or any(
                v - c > x + slack for v, x in zip(vs_g, x_low)):
            raise RuntimeError(
                f'minimum_time: no arc member (M={self.m}, b={self.b}, c={self.c}, '
                f'x0={self.x0}, y0={self.y0}, lambda={lam}, T={horizon})')
        member = Member(lam, horizon, -1)
        member.X = _knot_integral(ts, vs)
        member.Y = _knot_integral(ts_g, vs_g)
        return member

    def _finish(self, member):
        """Set the displacements X = int x and Y = int min(G, x + c)."""
        if not _COMPILED:                       # (C arrays need no lists)
            ts = [0.0] * 8
            xs = [0.0] * 8
        n = self._tracker(member, ts, xs)
        member.X = _integral(ts, xs, n)
        t1 = member.t1
        t2 = member.t2
        if t2 > t1:
            # x <= g = G - c on [t1, t2] and above it elsewhere: y = x + c there and
            # G outside (in three parts: int G - deficit would cancel terms of
            # order T^2 for a long motion)
            member.Y = (_partial_integral(self.gt, self.gv, self.gn, 0.0, t1)
                        + _partial_integral(ts, xs, n, t1, t2) + self.c * (t2 - t1)
                        + _partial_integral(self.gt, self.gv, self.gn, t2, member.T))
        else:
            member.Y = _integral(self.gt, self.gv, self.gn)

    def _tracker(self, member, ts, xs):
        """Fill the knots of the tracker path of a member (_solve_case); return their count."""
        r = self.r
        depth = self.depth
        x0 = self.x0
        horizon = member.T
        case = member.case
        left = _CASE_LEFT[case]
        right = _CASE_RIGHT[case]
        top = _CASE_TOP[case]
        ra = member.ra
        fb = member.fb
        ts[0] = 0.0
        xs[0] = x0
        n = 1
        if left == _V:
            ts[n] = ra
            xs[n] = x0 - r * ra
            n += 1
        elif left == _H:
            ts[n] = (x0 + depth) / r
            xs[n] = -depth
            ts[n + 1] = ra
            xs[n + 1] = -depth
            n += 2
        if top == _P:
            ts[n] = member.m1
            xs[n] = 0.5 * (member.pa + member.pb)
            n += 1
        elif top == _C:
            ts[n] = member.m1
            xs[n] = self.cap
            ts[n + 1] = member.m2
            xs[n + 1] = self.cap
            n += 2
        if right == _V:
            ts[n] = fb
            xs[n] = -r * (horizon - fb)
            n += 1
        elif right == _H:
            ts[n] = fb
            xs[n] = -depth
            ts[n + 1] = horizon - depth / r
            xs[n + 1] = -depth
            n += 2
        ts[n] = horizon
        xs[n] = 0.0
        n += 1
        # rounding can leave knots a hair out of order at a degenerate turn
        for i in range(1, n):
            if ts[i] < ts[i - 1]:
                ts[i] = ts[i - 1]
        return n

    def path(self, member):
        """Return the Path (rate form) of a member: x as built, y = min(G, x + c)."""
        if not _COMPILED:                       # (C arrays need no lists)
            ts = [0.0] * 16
            xs = [0.0] * 16
        horizon = member.T
        if member.case < 0:
            low_t, low_x = self.lowest(horizon)
            n = len(low_t)
            for i in range(n):
                ts[i] = low_t[i]
                xs[i] = low_x[i]
        else:
            n = self._tracker(member, ts, xs)
        self._leader(horizon)
        # every knot of x and of G, and the crossings, in order (controls()
        # joins the intervals that are shorter than rounding)
        if not _COMPILED:                       # (C arrays need no lists)
            knots = [0.0] * 24
        count = 0
        i = j = 0
        extra = 0 if member.case < 0 else 2
        while i < n or j < self.gn or extra > 0:
            t = _INF
            if i < n:
                t = ts[i]
            if j < self.gn and self.gt[j] < t:
                t = self.gt[j]
            if extra == 2 and member.t1 < t:
                t = member.t1
            elif extra == 1 and member.t2 < t:
                t = member.t2
            if i < n and ts[i] == t:
                i += 1
            elif j < self.gn and self.gt[j] == t:
                j += 1
            elif extra > 0:
                extra -= 1
            if count == 0 or t > knots[count - 1]:
                knots[count] = t
                count += 1
        out = Path()
        c = self.c
        x_prev = y_prev = 0.0
        i = j = 0
        for k in range(count):
            t = knots[k]
            # x and G at t, by their knots (both piecewise linear)
            while i + 2 < n and ts[i + 1] <= t:
                i += 1
            x = _between(ts[i], xs[i], ts[i + 1], xs[i + 1], t)
            while j + 2 < self.gn and self.gt[j + 1] <= t:
                j += 1
            g = _between(self.gt[j], self.gv[j], self.gt[j + 1], self.gv[j + 1], t)
            y = g if g < x + c else x + c
            if k > 0:
                h = t - knots[k - 1]
                if self.tracker_is_z:
                    out.append(t, (y - y_prev) / h, (x - x_prev) / h)
                else:
                    out.append(t, (x - x_prev) / h, (y - y_prev) / h)
            x_prev = x
            y_prev = y
        out.breaks[out.n] = horizon
        return out


def _between(t0, v0, t1, v1, t):
    """Return the value at t of the line through (t0, v0) and (t1, v1), clamped to them."""
    if t <= t0:
        return v0
    if t >= t1:
        return v1
    return v0 + (v1 - v0) * (t - t0) / (t1 - t0)


def arc_for(m, b, c, u0, z0, cone):
    """Return the Arc of a cut-off cone and the sign that maps it to A+."""
    if cone == 5 or cone == 1:
        return Arc(m, b, c, u0, z0), 1.0
    return Arc(m, b, c, -u0, -z0), -1.0


def _secant_root(function, low, high, f_low, f_high, tol):
    """
    Return a root of an increasing function in [low, high], f_low < 0 <= f_high.

    Illinois-type regula falsi: superlinear on smooth pieces, always kept in
    the bracket; returns (x, f(x)) with |f| <= tol or a bracket at rounding.
    """
    side = 0
    for _ in range(200):
        if abs(f_high) <= tol:
            return high, f_high
        if high - low <= _TIME * max(abs(high), abs(low), 1e-300):
            return high, f_high
        x = (low * f_high - high * f_low) / (f_high - f_low)
        if not low < x < high:
            x = 0.5 * (low + high)
        fx = function(x)
        if abs(fx) <= tol:
            return x, fx
        if fx < 0.0:
            low, f_low = x, fx
            if side == -1:
                f_high *= 0.5
            side = -1
        else:
            high, f_high = x, fx
            if side == 1:
                f_low *= 0.5
            side = 1
    return high, f_high


def _arc_dual(arc, horizon, dx, dy, scale):
    """
    Return (min over lambda of h_T(lambda) + lambda D_x - D_y, member, member').

    h_T(lambda) = Y - lambda X of the family member; its derivative in lambda
    is D_x - X, X non-increasing in lambda: the minimum is where X = D_x
    (member and member' bracket it when X jumps).
    """
    tol = _NEWTON * scale
    first = arc.member(0.0, horizon)
    if first.X <= dx + tol:
        return first.Y - dy, first, first
    last = arc.member(1.0, horizon)
    if last.X >= dx - tol:
        return last.Y - last.X + dx - dy, last, last
    cache = {}

    def excess(lam):
        found = arc.member(lam, horizon)
        cache[lam] = found
        return dx - found.X           # increasing in lambda
    lam, _ = _secant_root(excess, 0.0, 1.0, dx - first.X, dx - last.X, tol)
    member = cache.get(lam) or arc.member(lam, horizon)
    value = member.Y - lam * (member.X - dx) - dy
    other = member
    if abs(member.X - dx) > tol:
        # X jumps at lam: the neighbour on the other side of D_x
        step = 4.0 * _TIME
        other = arc.member(min(max(lam + (step if member.X > dx else -step), 0.0), 1.0),
                           horizon)
    return value, member, other


def _arc_newton(arc, t_face, member, dx, dy, scale, broyden):
    """
    Solve for the family member reaching (D_x, D_y) by Newton's method on (lambda, T).

    From ``member``; the Jacobian is by finite differences, and with
    ``broyden`` it is only updated (rank one) after the first step while
    the residual keeps falling by half. Steps are kept in lambda in [0, 1],
    T >= t_face, and halved until the residual falls. Returns the member, or
    None (then the caller falls back).
    """
    tol = _NEWTON * scale
    h_lam = _FINITE_DIFFERENCE
    lam = member.lam
    horizon = member.T
    a11 = a12 = a21 = a22 = 0.0
    fresh = True
    previous = _INF
    for _ in range(40):
        rx = member.X - dx
        ry = member.Y - dy
        size = max(abs(rx), abs(ry))
        if size <= tol:
            return member
        if size > 4.0 * previous:
            return None
        if fresh or not broyden or size > 0.5 * previous:
            d_lam = h_lam if lam + h_lam <= 1.0 else -h_lam
            by_lam = arc.member(lam + d_lam, horizon)
            h_t = _FINITE_DIFFERENCE * horizon
            by_t = arc.member(lam, horizon + h_t)
            a11 = (by_lam.X - member.X) / d_lam
            a12 = (by_t.X - member.X) / h_t
            a21 = (by_lam.Y - member.Y) / d_lam
            a22 = (by_t.Y - member.Y) / h_t
            fresh = False
        previous = size
        det = a11 * a22 - a12 * a21
        if det == 0.0:
            return None
        step_lam = -(rx * a22 - a12 * ry) / det
        step_t = -(a11 * ry - rx * a21) / det
        # the map is piecewise smooth: halve a step that crosses a kink and
        # does not lower the residual
        new = None
        new_lam = new_t = 0.0
        for _ in range(8):
            new_lam = min(max(lam + step_lam, 0.0), 1.0)
            new_t = max(horizon + step_t, t_face)
            new = arc.member(new_lam, new_t)
            if max(abs(new.X - dx), abs(new.Y - dy)) < size:
                break
            step_lam *= 0.5
            step_t *= 0.5
        else:
            return None
        if broyden:
            # rank-one update: J += (dr - J ds) ds^T / |ds|^2
            s1 = new_lam - lam
            s2 = new_t - horizon
            norm = s1 * s1 + s2 * s2
            if norm > 0.0:
                e1 = (new.X - member.X) - (a11 * s1 + a12 * s2)
                e2 = (new.Y - member.Y) - (a21 * s1 + a22 * s2)
                a11 += e1 * s1 / norm
                a12 += e1 * s2 / norm
                a21 += e2 * s1 / norm
                a22 += e2 * s2 / norm
        lam = new_lam
        horizon = new_t
        member = new
    return None


def _arc_nested(arc, t_face, dx, dy, scale):
    """Return the least T >= t_face of the dual condition, by nested monotone roots."""
    tol = _NEWTON * scale

    def gap(horizon):
        return _arc_dual(arc, horizon, dx, dy, scale)[0]
    f_low = gap(t_face)
    if f_low >= -tol:
        return t_face
    low, high = t_face, t_face
    step = 0.01 * t_face + 1e-12
    f_high = f_low
    while f_high < 0.0:
        low, f_low = high, f_high
        high = high + step
        step *= 2.0
        f_high = gap(high)
    return _secant_root(gap, low, high, f_low, f_high, tol)[0]


#: The methods of the arc solve (_arc_solution), as bits: Broyden's method
#: from a secant guess, then Newton's from the inner root of the dual; the
#: nested monotone roots are always the last resort.
BROYDEN, NEWTON = 1, 2
ARC_METHODS = BROYDEN | NEWTON


def _arc_solution(arc, t_face, end, dx, dy, scale, methods, with_path=True):
    """
    Return the least T >= t_face where the arc family reaches (D_x, D_y), and the path.

    Broyden's method on (lambda, T) from a secant guess of lambda between
    ``end`` (the member that ends the binding face at t_face) and the other
    end of the arc; should it fail, Newton's method from the member of the
    inner root at t_face, and should that fail, nested monotone roots (the
    dual condition of the module docstring, 3) find T, and the inner root
    the member. ``methods`` (bits of ARC_METHODS) leaves out the first two
    (the tests check the fallbacks alone). The path is a Path, or None
    without ``with_path`` (the same T).
    """
    if methods & BROYDEN:
        # the other end of the arc at t_face and a secant guess of lambda between
        other = arc.member(1.0 - end.lam, t_face)
        low, high = (end, other) if end.lam == 0.0 else (other, end)
        if low.X != high.X:
            guess = min(max((low.X - dx) / (low.X - high.X), 0.05), 0.95)
            start = arc.member(guess, t_face)
            for _ in range(4):
                if start.has_top:
                    break
                # x_L is the member of a range of lambda (a corner of the arc):
                # start away from the end it shares, where the member moves
                toward = other if start.X == end.X else end
                guess = 0.5 * (guess + toward.lam)
                start = arc.member(guess, t_face)
            found = _arc_newton(arc, t_face, start, dx, dy, scale, True)
            if found is not None:
                return found.T, arc.path(found) if with_path else None
    value, member, other = _arc_dual(arc, t_face, dx, dy, scale)
    if value < -_NEWTON * scale:
        found = None
        if methods & NEWTON:
            found = _arc_newton(arc, t_face, member, dx, dy, scale, False)
        if found is not None:
            return found.T, arc.path(found) if with_path else None
        horizon = _arc_nested(arc, t_face, dx, dy, scale)
        _, member, other = _arc_dual(arc, horizon, dx, dy, scale)
    if not with_path:
        return member.T, None
    path = arc.path(member)
    if other is not member and member.X != other.X:
        alpha = (dx - member.X) / (other.X - member.X)
        path = _blend(path, arc.path(other), min(max(alpha, 0.0), 1.0))
    return member.T, path


# ---------------------------------------------------------------------------
# The solver


def solve(m, b, c, u0, z0, du, dz, arc_methods=ARC_METHODS):
    """
    Return the minimum time T and an optimal path from v0 = (u0, z0) to rest with int v = D.

    Returns (T, critical, path): critical is the name of the binding face
    ('psi', 'phi2', 'phi1'), 'arc' or 'rest' (no motion, path None); the
    path is in rate form (breaks 0 .. T, u' rates, z' rates: lists), all
    dimensionless (module docstring). ``arc_methods``: see _arc_solution.
    """
    T, critical, path = _solve(m, b, c, u0, z0, du, dz, arc_methods, True)
    return T, critical, None if path is None else path.lists()


def minimum_time(m, b, c, u0, z0, du, dz):
    """
    Return (T, critical) of :func:`solve` without building its path.

    The same computation to the last bit (the path is built after T is
    known), so T is also the last of :func:`plan`'s bounds; the batch's CSV
    takes T_v from here.
    """
    T, critical, _ = _solve(m, b, c, u0, z0, du, dz, ARC_METHODS, False)
    return T, critical


def rest_minimum_times(m, b, c, du, dz):
    """
    Return the lists of T and of critical of :func:`minimum_time` from rest, row by row.

    ``du``, ``dz``: lists of the displacements (the batch's rows); one call
    for all of them, as the batch's loop runs faster in the kernel.
    """
    times = []
    names = []
    for i in range(len(du)):
        T, critical, _ = _solve(m, b, c, 0.0, 0.0, du[i], dz[i], ARC_METHODS, False)
        times.append(T)
        names.append(critical)
    return times, names


def plan(m, b, c, u0, z0, du, dz):
    """
    Return (T, critical, bounds, controls) of the minimum-time motion: solve, then controls.

    ``bounds`` are the segment boundaries (0 .. T) and ``controls`` the
    (M1, M2) = (u', z') of each segment (dimensionless, :func:`controls`
    with the motion's reach 1 + |D| + (b + c) T); no segments for no motion.
    """
    T, critical, path = _solve(m, b, c, u0, z0, du, dz, ARC_METHODS, True)
    if path is None:
        return 0.0, critical, [0.0], []
    bounds, rates = _controls(path, m, 1.0 + abs(du) + abs(dz) + (b + c) * T)
    return T, critical, bounds, rates


def _solve(m, b, c, u0, z0, du, dz, arc_methods, with_path):
    """Return solve(...) with its path as a Path (None without ``with_path``)."""
    if u0 == 0.0 and z0 == 0.0 and du == 0.0 and dz == 0.0:
        return 0.0, 'rest', None
    t_stop = abs(u0) / m
    if abs(z0) > t_stop:
        t_stop = abs(z0)
    t_face = double_integrator_time(u0, m, du)
    t_z = double_integrator_time(z0, 1.0, dz)
    if t_z > t_face:
        t_face = t_z
    if t_stop > t_face:
        t_face = t_stop
    size = abs(du) + abs(dz) + (b + c) * t_face + 1e-300
    # braking to rest along the straight line, then resting, is admissible for
    # every T >= t_stop: no face n with n.D <= n.p_stop can bind
    stop_u = 0.5 * u0 * t_stop
    stop_z = 0.5 * z0 * t_stop
    binding = 0
    least = _INF
    faces = [None] * 6
    face_tol = _FACE * size
    newton = _NEWTON
    for f in range(6):
        nu = _NORMAL_U[f]
        nz = _NORMAL_Z[f]
        target = nu * du + nz * dz
        if target - (nu * stop_u + nz * stop_z) < -face_tol:
            continue
        face = _face(f, m, b, c, u0, z0)
        faces[f] = face
        slack = (face.area(t_face) - target) / size
        if slack < -newton:
            # F_f is non-decreasing in T: a larger T only adds slack to the
            # faces already seen, so one pass gives the largest face bound
            t_face = face.bound(target, t_face, size)
            binding = f
            least = -_INF
        elif slack < least:
            binding = f
            least = slack
    # of two opposite normals one has n.(D - p_stop) >= 0: binding is set
    scale = abs(du) + abs(dz) + (b + c) * t_face + 1e-300
    for f in ((binding - 1) % 6, binding, (binding + 1) % 6):
        if faces[f] is None:
            faces[f] = _face(f, m, b, c, u0, z0)
    # the binding face runs from the vertex of cone (binding - 1) to that of
    # cone binding; along it the tangent (-n2, n1) grows (even when the two
    # ends coincide)
    tangent_u = -_NORMAL_Z[binding]
    tangent_z = _NORMAL_U[binding]
    if not _COMPILED:                       # (C arrays need no lists)
        values = [0.0] * 6
        known = [False] * 6
        along = [0.0, 0.0]
    for f in range(6):
        known[f] = False
    arcs = [None, None]
    for end in range(2):
        cone = (binding - 1 + end) % 6
        if cone_is_arc(m, cone):
            arc, sign = arc_for(m, b, c, u0, z0, cone)
            # A+ meets its leader's face (psi for M > 1, phi2 for M < 1) at
            # lambda = 0 and the phi1 face at lambda = 1
            member = arc.member(0.0 if binding % 3 in (0, 1) else 1.0, t_face)
            if arc.tracker_is_z:
                shift_u, shift_z = sign * member.Y, sign * member.X
            else:
                shift_u, shift_z = sign * member.X, sign * member.Y
            arcs[end] = (arc, sign, member)
        else:
            fa, fb = cone, (cone + 1) % 6
            for f in (fa, fb):
                if not known[f]:
                    face = faces[f]
                    values[f] = face.area(t_face)
                    known[f] = True
            ua = _VERTEX[4 * cone]
            ub = _VERTEX[4 * cone + 1]
            za = _VERTEX[4 * cone + 2]
            zb = _VERTEX[4 * cone + 3]
            shift_u = ua * values[fa] + ub * values[fb]
            shift_z = za * values[fa] + zb * values[fb]
        along[end] = tangent_u * shift_u + tangent_z * shift_z
    target_t = tangent_u * du + tangent_z * dz
    slack = _FACE * scale
    arc_info = None
    if target_t < along[0] - slack and arcs[0] is not None:
        arc_info = arcs[0]
    elif target_t > along[1] + slack and arcs[1] is not None:
        arc_info = arcs[1]
    if arc_info is None:
        width = along[1] - along[0]
        alpha = (target_t - along[0]) / width if width > 0.0 else 0.0
        alpha = 0.0 if alpha < 0.0 else (1.0 if alpha > 1.0 else alpha)
        if not with_path:
            return t_face, FACES[binding][0], None
        return t_face, FACES[binding][0], _face_path(t_face, binding, faces, arcs, alpha)
    arc, sign, end_member = arc_info
    if arc.tracker_is_z:
        dx, dy = sign * dz, sign * du
    else:
        dx, dy = sign * du, sign * dz
    horizon, path = _arc_solution(arc, t_face, end_member, dx, dy, scale, arc_methods,
                                  with_path)
    if sign < 0.0 and path is not None:
        path.negate()
    return horizon, 'arc', path


def _face_path(horizon, binding, faces, arcs, alpha):
    """Return (1 - alpha) first end + alpha second end of the binding face, as a Path."""
    parts = []
    for end in range(2):
        weight = alpha if end else 1.0 - alpha
        if weight == 0.0:
            continue
        if arcs[end] is not None:
            arc, sign, member = arcs[end]
            w = sign * weight
            parts.append((arc.path(member), w, 0.0, 0.0, w))
            continue
        cone = (binding - 1 + end) % 6
        (ua, ub), (za, zb) = VERTICES[cone]
        for f, wu, wz in ((cone, ua, za), ((cone + 1) % 6, ub, zb)):
            if wu != 0.0 or wz != 0.0:
                profile = Path()
                faces[f].profile(horizon, profile)
                parts.append((profile, weight * wu, 0.0, weight * wz, 0.0))
    out = Path()
    _combine(parts, horizon, out)
    return out


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), (
    'double_integrator_time', 'face_lines', 'rest_profile', 'Face', 'face_value',
    'vertex_displacement', 'cone_is_arc', 'Path', 'controls', 'end_state', 'Member', 'Arc',
    'arc_for', 'solve', 'minimum_time', 'rest_minimum_times', 'plan'))
