"""
Time-optimal motions from a moving start, and the minimum-time stop (no ROS).

In the dimensionless variables (2.6) write, as in :mod:`velocity_limited`
(docs/paper-notes.md, notation), ``u = psi' = J phi1' + I2 phi2'`` and
``z = I2 phi2'``: ``u' = M1``, ``z' = M2`` (2.7), the torque limits (2.10)
are the box B = [-M, M] x [-1, 1] of rates and the velocity limits (2.11)
the parallelogram P = {|z| <= b = I2 a2, |u - z| <= c = J a1}. The start
velocity v0 = (u0, z0) lies in P; the target is reached at rest with the
displacements int u = Delta psi, int z = I2 Delta phi2.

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
   the minimum of a few lines in t (``_face_lines``), a rate-admissible
   path (the slopes are checked in the docstring of ``_face_lines``), so
   the face value F_n(T) is exact, piecewise quadratic and non-decreasing
   in T. Every T with n.D > F_n(T) is too short: each face gives a lower
   bound, found by Newton's method in a bracket, to rounding. In four of the
   six cones between consecutive normals the vertex of Q_T(t) is the
   intersection of the two support lines (``_vertex``) and is
   rate-admissible, so R_T has a corner there. The largest face bound T_f
   leaves D on a face; if D lies between the face's two end motions, their
   convex combination (admissible by convexity) reaches it in T_f, which is
   then the minimum time: proved, given that the combination reaches D,
   which the integration's end error states (a plan that misses raises).
3. Arcs. In one pair of opposite cones the vertex slews too fast: between
   the psi and phi1 normals when M > 1 (z would follow u at rate M),
   between the phi2 and phi1 normals when M < 1 (u would follow z at
   rate 1). There R_T is cut off by an arc, and the face next to it ends
   at the arc's end. In such a cone (``_Arc``) the leading coordinate y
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
   the costate argument that follows, and is checked against the LP's
   support functions and minimum times in the tests. The costate rises at
   rate lambda where x > g, falls at rate 1 - lambda where x < g, vanishes
   on holds, and x follows its sign. The set {x < g} is one interval
   [t1, t2] (x - g is quasi-convex), so x falls and/or rises before t1,
   rises and/or falls inside, falls and/or rises after t2, with matching
   signs. Every such path is one of the cases of ``_Arc._solve_case``: a
   left turn ra (after a fall from x0 or a hold at -d, or none: rising at
   once, falling onto the cap, falling through the deficit), a peak or a
   hold at the cap, and the mirror cases on the right. The costate's zeros
   give two equations, lambda (t1 - ra) = (1 - lambda) (m1 - t1) and
   lambda (fb - t2) = (1 - lambda) (t2 - m2) (m1, m2 the ends of the top),
   linear in the crossings t1, t2, or sign conditions where a turn is
   pinned. The member of lambda gives the support value
   h_T(lambda) = Y - lambda X (X = int x, Y = int y); at lambda = 0 and 1
   it is the end of the faces next to the arc. If D lies beyond such an
   end, then by Lagrangian duality D is in R_T exactly when
   min over lambda of [h_T(lambda) + lambda D_x] >= D_y, and the least
   such T is where the member reaches D: Newton's method on (lambda, T)
   solves it to rounding, with nested monotone roots (lambda inside, T
   outside) as the fallback should Newton fail.

Without a start velocity this is a second route to the answers of
:mod:`velocity_limited` (which mirrors half paths): the tests check both
agree. The minimum-time stop (free final position) brakes along the
straight line from v0 to 0 in max(|u0| / M, |z0|): each coordinate alone
needs that long, and the line stays in P by convexity (proved).

Public functions take and return SI units and the paper's absolute angles.
"""

from dataclasses import dataclass
import math

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.motion import at_rest, integrate, Motion, TimeOptimalPlan
from twolink_reach_ros.core.relay import check_configuration, TargetError

#: The six face normals in the (u, z) plane, in the order of their angles,
#: with the name of the coordinate that is critical on each.
FACES = (('psi', (1.0, 0.0)), ('phi2', (0.0, 1.0)), ('phi1', (-1.0, 1.0)),
         ('psi', (-1.0, 0.0)), ('phi2', (0.0, -1.0)), ('phi1', (1.0, -1.0)))


class StartVelocityError(TargetError):
    """A start velocity beyond a velocity limit (2.5)."""


def check_start_velocity(parameters, velocity):
    """
    Return the start velocity (rad/s, paper's phi) within the limits (2.5).

    A velocity beyond a limit by at most tolerances.START_VELOCITY (relative)
    is clipped to it; beyond that, raise :class:`StartVelocityError` whose
    one-line reason names the link and both numbers.
    """
    values = check_configuration('start_velocity', velocity, unit='rad/s')
    limits = (parameters.max_velocity1, parameters.max_velocity2)
    result = []
    for index, (value, limit) in enumerate(zip(values, limits)):
        if abs(value) > limit * (1.0 + tolerances.START_VELOCITY):
            raise StartVelocityError(
                f"start velocity phi{index + 1}' = {value:.9g} rad/s is beyond the limit "
                f'a{index + 1} = {limit:.9g} rad/s of link {index + 1} (2.5)')
        result.append(min(max(value, -limit), limit))
    return result[0], result[1]


# ---------------------------------------------------------------------------
# Dimensionless state and the unconstrained problem (section 3, moving start)


def _dimensionless(parameters, start, start_velocity, target):
    """Return (u0, z0, Du, Dz) of (2.6): the decoupled coordinates (paper-notes, notation)."""
    p = parameters
    tau = p.time_scale
    w1, w2 = start_velocity[0] * tau, start_velocity[1] * tau      # (2.6)
    b, c = p.I2 * p.a2, p.J * p.a1
    z0 = min(max(p.I2 * w2, -b), b)                                # z = I2 phi2'
    u0 = z0 + min(max(p.J * w1, -c), c)                            # u = J phi1' + I2 phi2'
    d1 = target[0] - start[0]                                      # phi_i^T of (2.6)
    d2 = target[1] - start[1]
    return u0, z0, p.J * d1 + p.I2 * d2, p.I2 * d2


def _double_integrator_time(v0, a, d):
    """
    Return the least time from (0, v0) to (d, 0) under |x''| <= a (bang-bang, one switching).

    Accelerate towards d (or brake, when braking at once overshoots d),
    then brake to rest at d: the peak velocity is sqrt(a |d| + v0^2 / 2).
    """
    braking = v0 * abs(v0) / (2.0 * a)
    sign = 1.0 if d >= braking else -1.0
    peak = sign * math.sqrt(max(sign * a * d + 0.5 * v0 * v0, 0.0))
    return max((2.0 * peak - v0) * sign / a, 0.0)


def minimum_time_unconstrained(parameters, start, start_velocity, target):
    """
    Return the minimum time (s) under the torque limits (2.4) alone.

    Without the velocity limits psi and phi2 are independent double
    integrators (paper-notes, notation), so this is the larger of their two minimum
    times from the moving start (:func:`_double_integrator_time`). Only
    the time is returned: the faster coordinate may arrive first and rest
    or be slowed to arrive together, both take this long.
    """
    start = check_configuration('start', start)
    target = check_configuration('target', target)
    velocity = check_start_velocity(parameters, start_velocity)
    u0, z0, du, dz = _dimensionless(parameters, start, velocity, target)
    t_psi = _double_integrator_time(u0, parameters.M, du)          # psi'' = M1
    t_z = _double_integrator_time(z0, 1.0, dz)                     # I2 phi2'' = M2
    return max(t_psi, t_z) * parameters.time_scale


# ---------------------------------------------------------------------------
# Faces: the maximum of n.v over Q_T(t) as the lower envelope of lines


def _face_lines(face, m, b, c, u0, z0):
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


def _envelope(lines, horizon):
    """
    Return the segments (t0, t1, A, s, tau) of min_k (a_k + tau_k T + s_k t) on [0, T].

    A = a + tau T. The minimum of lines is concave: in the order of
    decreasing slope each line takes over from the last (a monotone hull).
    """
    items = sorted((-s, a + tau * horizon, tau) for a, s, tau in lines)
    hull = []                                   # (slope, A, tau, start)
    for neg_s, value, tau in items:
        slope = -neg_s
        if hull and hull[-1][0] == slope:
            continue                            # same slope, not lower
        start = -math.inf
        while hull:
            s0, v0, _, t0 = hull[-1]
            start = (value - v0) / (s0 - slope)
            if start <= t0:
                hull.pop()
                start = -math.inf
            else:
                break
        hull.append((slope, value, tau, start))
    segments = []
    for i, (slope, value, tau, t0) in enumerate(hull):
        t1 = hull[i + 1][3] if i + 1 < len(hull) else math.inf
        low, high = max(t0, 0.0), min(t1, horizon)
        if high > low:
            segments.append((low, high, value, slope, tau))
    return segments


def _face_value(lines, horizon):
    """Return F(T) = int_0^T min of lines, dF/dT (the line at t = T is 0) and the segments."""
    total = derivative = 0.0
    segments = _envelope(lines, horizon)
    for t0, t1, value, slope, tau in segments:
        total += value * (t1 - t0) + 0.5 * slope * (t1 * t1 - t0 * t0)
        derivative += tau * (t1 - t0)
    return total, derivative, segments


def _face_bound(lines, target, t_low, scale):
    """
    Return the least T >= t_low with F(T) >= target (F non-decreasing), to rounding.

    Newton's method on the piecewise-quadratic F, kept in a bracket.
    Returns T and the envelope's segments at T.
    """
    value, slope, segments = _face_value(lines, t_low)
    tol = tolerances.NEWTON * scale
    if value >= target - tol:
        return t_low, segments
    low, high, t = t_low, math.inf, t_low
    for _ in range(100):
        step = (target - value) / slope if slope > 0.0 else math.inf
        guess = t + step
        if not low < guess < high:
            guess = 0.5 * (low + high) if high < math.inf else 2.0 * t + 1.0
        t = guess
        value, slope, segments = _face_value(lines, t)
        if abs(value - target) <= tol:
            return t, segments
        if value < target:
            low = t
        else:
            high = t
        if high < math.inf and high - low <= tolerances.TIME * high:
            return high, _envelope(lines, high)
    raise RuntimeError(f'moving_start: no face bound (lines={lines}, target={target})')


def _support_profile(lines, horizon, segments=None):
    """Return the knots (ts, vs) of the lower envelope of ``lines`` on [0, T]."""
    if segments is None:
        segments = _envelope(lines, horizon)
    ts = [seg[0] for seg in segments] + [horizon]
    vs = [seg[2] + seg[3] * seg[0] for seg in segments]
    last = segments[-1]
    vs.append(last[2] + last[3] * horizon)
    return ts, vs


# ---------------------------------------------------------------------------
# Piecewise-linear velocity paths on [0, T]


def _resample(ts, vs, grid):
    """Return the values of the PL function (ts, vs) at the sorted ``grid`` (clamped)."""
    out = []
    i = 0
    first, last = ts[0], ts[-1]
    for t in grid:
        if t <= first:
            out.append(vs[0])
            continue
        if t >= last:
            out.append(vs[-1])
            continue
        while ts[i + 1] < t:
            i += 1
        t0, t1 = ts[i], ts[i + 1]
        out.append(vs[i] + (vs[i + 1] - vs[i]) * (t - t0) / (t1 - t0) if t1 > t0
                   else vs[i + 1])
    return out


def _partial_integral(ts, vs, low, high):
    """Return the exact integral of the PL function (ts, vs) over [low, high]."""
    total = 0.0
    for i in range(len(ts) - 1):
        t0, t1 = ts[i], ts[i + 1]
        if t1 <= low or t0 >= high or t1 <= t0:
            continue
        a, b = max(t0, low), min(t1, high)
        slope = (vs[i + 1] - vs[i]) / (t1 - t0)
        total += (vs[i] + slope * (0.5 * (a + b) - t0)) * (b - a)
    return total


def _merge(*knot_lists):
    """Return the sorted union of knot lists (times closer than rounding are one)."""
    merged = sorted(set().union(*knot_lists))
    if not merged:
        return merged
    eps = tolerances.SEGMENT * max(abs(merged[-1]), 1e-300)
    out = [merged[0]]
    for t in merged[1:]:
        if t - out[-1] > eps:
            out.append(t)
        else:
            out[-1] = t if t == merged[-1] else out[-1]
    return out


def _integral(ts, vs):
    """Return the exact integral of a PL function (trapezoids)."""
    return sum(0.5 * (vs[i] + vs[i + 1]) * (ts[i + 1] - ts[i]) for i in range(len(ts) - 1))


@dataclass
class _Path:
    """A velocity path: knots ts with u and z at each (dimensionless)."""

    ts: list
    us: list
    zs: list

    def displacement(self):
        return _integral(self.ts, self.us), _integral(self.ts, self.zs)

    def negated(self):
        return _Path(self.ts, [-u for u in self.us], [-z for z in self.zs])


def _path(u_knots, z_knots):
    """Return the _Path of the PL functions u and z, each (ts, vs)."""
    ts = _merge(u_knots[0], z_knots[0])
    return _Path(ts, _resample(*u_knots, ts), _resample(*z_knots, ts))


def _blend(first, second, alpha):
    """Return (1 - alpha) first + alpha second, an admissible path by convexity."""
    ts = _merge(first.ts, second.ts)
    u1, z1 = _resample(first.ts, first.us, ts), _resample(first.ts, first.zs, ts)
    u2, z2 = _resample(second.ts, second.us, ts), _resample(second.ts, second.zs, ts)
    beta = 1.0 - alpha
    return _Path(ts, [beta * a + alpha * b for a, b in zip(u1, u2)],
                 [beta * a + alpha * b for a, b in zip(z1, z2)])


def _combine(f, g, sign):
    """Return the knots of f + sign * g (PL functions as (ts, vs))."""
    ts = _merge(f[0], g[0])
    return ts, [a + sign * b for a, b in zip(_resample(*f, ts), _resample(*g, ts))]


# ---------------------------------------------------------------------------
# Arcs: the family of extremal paths in the cut-off cones (module docstring, 3)


class _Member:
    """One path of the arc family: its turns, crossings and displacements."""

    __slots__ = ('lam', 'T', 'case', 'ra', 'fb', 'pa', 'pb', 't1', 't2', 'top', 'X', 'Y')


class _Arc:
    """
    The arc family of the cone A+ (next to +psi when M > 1, to +phi2 when M < 1).

    The tracker x (z when M > 1, u when M < 1) moves at rate r = min(M, 1)
    between the floor -depth and the cap; the leader y = min(G, x + c)
    follows it, G its box profile; g = G - c (module docstring, 3). The
    opposite cone A- is this one for the start (-u0, -z0), negated.
    """

    def __init__(self, m, b, c, u0, z0):
        self.m, self.b, self.c = m, b, c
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
        self._hint = None

    def leader(self, horizon):
        """Return the knots (ts, vs) of G on [0, T] and the ends of g's rising, falling sides."""
        m, b, y0 = self.m, self.b, self.y0
        if m > 1.0:
            tp = min(max((m * horizon - y0) / (2.0 * m), 0.0), horizon)
            return [0.0, tp, horizon], [y0, y0 + m * tp, 0.0], tp, tp
        q1 = min(b - y0, 0.5 * (horizon - y0))
        q2 = max(horizon - b, 0.5 * (horizon - y0))
        q1 = min(max(q1, 0.0), horizon)
        q2 = min(max(q2, q1), horizon)
        return [0.0, q1, q2, horizon], [y0, y0 + q1, horizon - q2, 0.0], q1, q2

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

    def _solve_case(self, case, lam, horizon):
        """
        Return (ra, fb, P_a, P_b, t1, t2) of one case from its costate equations, or None.

        The rising line x = P_a + r t leaves the left turn ra and meets g's
        rising side at t1; the falling line x = P_b - r t meets g's falling
        side at t2 and enters the right turn fb. Left: 'V' falls from x0 and
        turns, 'H' holds at -depth first, 'S' rises from the start, 'D'
        (M < 1) falls onto the cap, 'F' falls through the deficit into the
        right turn (no mountain). Right: 'V', 'H', 'E' falls to rest at T,
        'U' (M < 1) rises from the cap, 'R' rises through the deficit to rest
        at T. Top: 'P' a peak, 'C' held at the cap, 'N' none (F and R). The
        unknowns are the crossings: P_a = g0 + k t1 and P_b = q - k t2
        (q = sg T - c), so that every turn is affine in (t1, t2) with
        coefficients of order one however close M is to 1.
        """
        left, right, top = case
        r, k, c, g0, depth, cap, x0, sg = (self.r, self.k, self.c, self.g0, self.depth,
                                           self.cap, self.x0, self.sg)
        mu = 1.0 - lam
        q = sg * horizon - c
        if top == 'N':
            if left == 'F':
                # the lowest path x_L, the deficit on its fall
                fb = {'V': 0.5 * (x0 + r * horizon) / r, 'H': (x0 + depth) / r,
                      'E': horizon}[right]
                return 0.0, fb, x0, x0, (x0 - g0) / (sg + r), (q - x0) / k
            # the lowest path x_L, the deficit on its final rise
            ra = {'V': 0.5 * (x0 + r * horizon) / r, 'H': horizon - depth / r, 'S': 0.0}[left]
            pa = -r * horizon
            return ra, horizon, pa, r * horizon, (pa - g0) / k, horizon - c / (sg + r)
        # left turn ra = a0 + a1 t1, right turn fb = b0 + b2 t2
        if left == 'V':
            a0, a1 = (x0 - g0) / (2.0 * r), -k / (2.0 * r)        # P_a = x0 - 2 r ra
        elif left == 'H':
            a0, a1 = (-depth - g0) / r, -k / r                  # P_a = -depth - r ra
        if right == 'V':
            b0, b2 = (q + r * horizon) / (2.0 * r), -k / (2.0 * r)   # P_b = 2 r fb - r T
        elif right == 'H':
            b0, b2 = (q + depth) / r, -k / r                    # P_b = r fb - depth
        t1 = t2 = None
        if left == 'S':
            t1 = (x0 - g0) / k
        elif left == 'D':
            t1 = (x0 - cap) / r                                 # onto the cap: t1 = m1
        if right == 'E':
            t2 = (q - r * horizon) / k
        elif right == 'U':
            t2 = horizon + cap / r                              # from the cap: t2 = m2
        if top == 'C':
            # E1: t1 - lam ra - mu m1 = 0, m1 = (cap - P_a) / r; E2 likewise
            if t1 is None:
                c0, c1 = (cap - g0) / r, -k / r
                t1 = (lam * a0 + mu * c0) / (1.0 - lam * a1 - mu * c1)
            if t2 is None:
                d0, d2 = (q - cap) / r, -k / r
                t2 = (lam * b0 + mu * d0) / (1.0 - lam * b2 - mu * d2)
        else:
            # peak tm = (P_b - P_a) / (2 r)
            pa0, pa1 = (x0, 0.0) if left == 'S' else (g0, k)
            pb0, pb2 = (r * horizon, 0.0) if right == 'E' else (q, -k)
            mid = (pb0 - pa0) / (2.0 * r)
            if t1 is None and t2 is None:
                e11 = 1.0 - lam * a1 + mu * pa1 / (2.0 * r)
                e12 = -mu * pb2 / (2.0 * r)
                e21 = -mu * pa1 / (2.0 * r)
                e22 = lam * b2 - 1.0 + mu * pb2 / (2.0 * r)
                f1 = lam * a0 + mu * mid
                f2 = -lam * b0 - mu * mid
                det = e11 * e22 - e12 * e21
                if det == 0.0:
                    return None
                t1 = (f1 * e22 - e12 * f2) / det
                t2 = (e11 * f2 - e21 * f1) / det
            elif t1 is None:
                # E1 with t2 fixed: t1 - lam ra - mu tm = 0
                tm_rest = mid + pb2 * t2 / (2.0 * r)
                t1 = (lam * a0 + mu * tm_rest) / (1.0 - lam * a1 + mu * pa1 / (2.0 * r))
            elif t2 is None:
                # E2 with t1 fixed: lam fb - t2 + mu tm = 0
                tm_rest = mid - pa1 * t1 / (2.0 * r)
                t2 = (lam * b0 + mu * tm_rest) / (1.0 - lam * b2 - mu * pb2 / (2.0 * r))
        if left in ('S', 'D'):
            ra, pa = 0.0, x0
        else:
            ra, pa = a0 + a1 * t1, g0 + k * t1
        if right in ('E', 'U'):
            fb, pb = horizon, r * horizon
        else:
            fb, pb = b0 + b2 * t2, q - k * t2
        return ra, fb, pa, pb, t1, t2

    def _check(self, case, lam, horizon, solved, rise_end, fall_start):
        """
        Build the member of a solved case if it meets every condition of its case.

        The conditions: the turns in their ranges (a fall reaches -depth only
        after th, a hold ends at th2 at the latest), the order
        ra <= t1 <= m1 <= m2 <= t2 <= fb, the crossings t1 on the rising
        and t2 on the falling side of g (or on its plateau for F, R, D, U),
        and the costate's sign where a turn is pinned (S, E, F, R).
        """
        left, right, top = case
        ra, fb, pa, pb, t1, t2 = solved
        r, k, depth, cap, x0, sg = self.r, self.k, self.depth, self.cap, self.x0, self.sg
        eps = tolerances.ARC_CASE * (horizon + (x0 + depth) / r)
        # crossings found by dividing by k = sg - r carry rounding times sg / k
        loose = eps * (1.0 + sg / k)
        th, th2 = (x0 + depth) / r, horizon - depth / r
        mu = 1.0 - lam
        if not (-eps <= ra <= fb + eps and fb <= horizon + eps):
            return None
        if left == 'V' and ra > th + eps or left == 'H' and ra < th - eps:
            return None
        if right == 'V' and fb < th2 - eps or right == 'H' and fb > th2 + eps:
            return None
        on_plateau = [left == 'D', right == 'U']
        slack = [loose if left == 'S' or right == 'R' else eps,
                 loose if right == 'E' or left == 'F' else eps]
        if top == 'N':
            if left == 'F':
                if right == 'E' and abs(x0 - r * horizon) > eps * r:
                    return None
                if self.plateau and t1 > rise_end:
                    # still above g at its plateau: enters where x = b - c
                    t1 = (x0 - cap) / r
                    on_plateau[0] = True
                if right != 'E' and mu * (t2 - t1) > lam * (fb - t2) + loose:
                    return None                # p(t1) <= 0: no rise before fb
                m1 = m2 = t1
            else:
                if left == 'S' and abs(x0 + r * horizon) > eps * r:
                    return None
                if self.plateau and t2 < fall_start:
                    # above g's plateau before it ends: leaves where x = b - c
                    t2 = horizon + cap / r
                    on_plateau[1] = True
                if left != 'S' and mu * (t2 - t1) > lam * (t1 - ra) + loose:
                    return None                # p(t2) >= 0: no fall after ra
                m1 = m2 = t2
            for i, t in enumerate((t1, t2)):
                if on_plateau[i] and not rise_end - eps <= t <= fall_start + eps:
                    return None
        elif top == 'P':
            if 0.5 * (pa + pb) > cap + eps * r:
                return None
            m1 = m2 = (pb - pa) / (2.0 * r)
        else:
            m1 = (x0 - cap) / r if left == 'D' else (cap - pa) / r
            m2 = horizon + cap / r if right == 'U' else (pb - cap) / r
            if left == 'D' and (x0 <= cap or m1 < rise_end - eps):
                return None                    # x0 above the cap, onto it on the plateau
            if right == 'U' and (cap >= 0.0 or m2 > fall_start + eps):
                return None                    # from the cap below 0, on the plateau
            if m1 > m2 + eps:
                return None
        if top != 'N':
            if left == 'S' and lam * t1 - mu * (m1 - t1) > slack[0]:
                return None                    # the costate at 0 would be < 0
            if right == 'E' and lam * (horizon - t2) - mu * (t2 - m2) > slack[1]:
                return None
        if not (ra - slack[0] <= t1 <= m1 + slack[0] and m2 - slack[1] <= t2 <= fb + slack[1]
                and (on_plateau[0] or t1 <= rise_end + slack[0])
                and (on_plateau[1] or t2 >= fall_start - slack[1])):
            return None
        member = _Member()
        member.lam, member.T, member.case = lam, horizon, case
        member.ra, member.fb = min(max(ra, 0.0), fb), min(fb, horizon)
        member.pa, member.pb = pa, pb
        member.t1, member.t2 = min(max(t1, member.ra), m1), max(min(t2, member.fb), m2)
        member.top = (m1, m2)
        return member

    def member(self, lam, horizon):
        """
        Return the optimal path of the one-dimensional problem for ``lam`` (a _Member).

        Tries the cases (left turn: V falls and turns, H holds at -depth, S rises
        from the start; right: V, H, E falls to the end; top: P a peak, C
        held at the cap), the last successful case first.
        """
        ts_g, vs_g, rise_end, fall_start = self.leader(horizon)
        cases = _ARC_CASES if self._hint is None else (self._hint,) + _ARC_CASES
        for case in cases:
            solved = self._solve_case(case, lam, horizon)
            if solved is None:
                continue
            found = self._check(case, lam, horizon, solved, rise_end, fall_start)
            if found is not None:
                self._hint = case
                self._finish(found, ts_g, vs_g)
                return found
        return self._fallback(lam, horizon, ts_g, vs_g)

    def _fallback(self, lam, horizon, ts_g, vs_g):
        """Return the lowest path when no deficit is possible (g <= x_L everywhere)."""
        ts, vs = self.lowest(horizon)
        g = [v - self.c for v in _resample(ts_g, vs_g, ts)]
        x_low = _resample(ts, vs, ts_g)
        scale = self.depth + self.c + horizon
        if any(a > b + tolerances.ARC_CASE * scale for a, b in zip(g, vs)) or any(
                v - self.c > x + tolerances.ARC_CASE * scale for v, x in zip(vs_g, x_low)):
            raise RuntimeError(
                f'moving_start: no arc member (M={self.m}, b={self.b}, c={self.c}, '
                f'x0={self.x0}, y0={self.y0}, lambda={lam}, T={horizon})')
        member = _Member()
        member.lam, member.T, member.case = lam, horizon, None
        member.X, member.Y = _integral(ts, vs), _integral(ts_g, vs_g)
        return member

    def _finish(self, member, ts_g, vs_g):
        """Set the displacements X = int x and Y = int min(G, x + c) = int G - deficit."""
        ts, xs = self.tracker(member)
        member.X = _integral(ts, xs)
        t1, t2 = member.t1, member.t2
        deficit = 0.0
        if t2 > t1:
            # x <= g = G - c on [t1, t2] and above it elsewhere
            deficit = (_partial_integral(ts_g, vs_g, t1, t2) - self.c * (t2 - t1)
                       - _partial_integral(ts, xs, t1, t2))
        member.Y = _integral(ts_g, vs_g) - deficit

    def tracker(self, member):
        """Return the knots (ts, xs) of the tracker path of a member (see _solve_case)."""
        r, depth, cap, x0, horizon = self.r, self.depth, self.cap, self.x0, member.T
        left, right, top = member.case
        ra, fb = member.ra, member.fb
        ts, xs = [0.0], [x0]
        if left == 'V':
            ts.append(ra)
            xs.append(x0 - r * ra)
        elif left == 'H':
            ts += [(x0 + depth) / r, ra]
            xs += [-depth, -depth]
        if top == 'P':
            ts.append(member.top[0])
            xs.append(0.5 * (member.pa + member.pb))
        elif top == 'C':
            ts += list(member.top)
            xs += [cap, cap]
        if right == 'V':
            ts += [fb, horizon]
            xs += [-r * (horizon - fb), 0.0]
        elif right == 'H':
            ts += [fb, horizon - depth / r, horizon]
            xs += [-depth, -depth, 0.0]
        else:
            ts.append(horizon)
            xs.append(0.0)
        # rounding can leave knots a hair out of order at a degenerate turn
        for i in range(1, len(ts)):
            if ts[i] < ts[i - 1]:
                ts[i] = ts[i - 1]
        return ts, xs

    def path(self, member):
        """Return the (u, z) _Path of a member: x as built, y = min(G, x + c)."""
        horizon = member.T
        ts_g, vs_g, _, _ = self.leader(horizon)
        if member.case is None:
            ts_x, xs = self.lowest(horizon)
        else:
            ts_x, xs = self.tracker(member)
        crossings = [member.t1, member.t2] if member.case is not None else []
        ts = _merge(ts_x, ts_g, crossings)
        x = _resample(ts_x, xs, ts)
        g = _resample(ts_g, vs_g, ts)
        y = [min(a, b + self.c) for a, b in zip(g, x)]
        if self.tracker_is_z:
            return _Path(ts, y, x)
        return _Path(ts, x, y)


_ARC_CASES = (tuple((left, right, top) for top in ('P', 'C')
                    for left in ('V', 'H', 'S') + (('D',) if top == 'C' else ())
                    for right in ('V', 'H', 'E') + (('U',) if top == 'C' else ()))
              + tuple(('F', right, 'N') for right in ('V', 'H', 'E'))
              + tuple((left, 'R', 'N') for left in ('V', 'H', 'S')))


def _secant_root(function, low, high, f_low, f_high, tol, start=None):
    """
    Return a root of an increasing function in [low, high], f_low < 0 <= f_high.

    Illinois-type regula falsi: superlinear on smooth pieces, always kept in
    the bracket; returns (x, f(x)) with |f| <= tol or a bracket at rounding.
    """
    x, fx = high, f_high
    if start is not None and low < start < high:
        x = start
        fx = function(x)
        if fx < 0.0:
            low, f_low = x, fx
        else:
            high, f_high = x, fx
        if abs(fx) <= tol:
            return x, fx
    side = 0
    for _ in range(200):
        if abs(f_high) <= tol:
            return high, f_high
        if high - low <= tolerances.TIME * max(abs(high), abs(low), 1e-300):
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
    tol = tolerances.NEWTON * scale
    first = arc.member(0.0, horizon)
    if first.X <= dx + tol:
        return first.Y - dy, first, first
    last = arc.member(1.0, horizon)
    if last.X >= dx - tol:
        return last.Y - last.X + dx - dy, last, last
    cache = {}

    def excess(lam):
        member = arc.member(lam, horizon)
        cache[lam] = member
        return dx - member.X          # increasing in lambda
    lam, _ = _secant_root(excess, 0.0, 1.0, dx - first.X, dx - last.X, tol)
    member = cache.get(lam) or arc.member(lam, horizon)
    value = member.Y - lam * (member.X - dx) - dy
    other = member
    if abs(member.X - dx) > tol:
        # X jumps at lam: the neighbour on the other side of D_x
        step = 4.0 * tolerances.TIME
        other = arc.member(min(max(lam + (step if member.X > dx else -step), 0.0), 1.0),
                           horizon)
    return value, member, other


def _arc_newton(arc, t_face, member, dx, dy, scale, broyden=False):
    """
    Solve for the family member reaching (D_x, D_y) by Newton's method on (lambda, T).

    From ``member``; the Jacobian is by finite differences, and with
    ``broyden`` it is only updated (rank one) after the first step while
    the residual keeps falling by half. Steps are kept in lambda in [0, 1],
    T >= t_face, and halved until the residual falls. Returns the member, or
    None (then the caller falls back).
    """
    tol = tolerances.NEWTON * scale
    h_lam = tolerances.FINITE_DIFFERENCE
    lam, horizon = member.lam, member.T
    jacobian = None
    previous = math.inf
    for _ in range(40):
        rx, ry = member.X - dx, member.Y - dy
        size = max(abs(rx), abs(ry))
        if size <= tol:
            return member
        if size > 4.0 * previous:
            return None
        if jacobian is None or not broyden or size > 0.5 * previous:
            d_lam = h_lam if lam + h_lam <= 1.0 else -h_lam
            by_lam = arc.member(lam + d_lam, horizon)
            h_t = tolerances.FINITE_DIFFERENCE * horizon
            by_t = arc.member(lam, horizon + h_t)
            jacobian = [(by_lam.X - member.X) / d_lam, (by_t.X - member.X) / h_t,
                        (by_lam.Y - member.Y) / d_lam, (by_t.Y - member.Y) / h_t]
        previous = size
        a11, a12, a21, a22 = jacobian
        det = a11 * a22 - a12 * a21
        if det == 0.0:
            return None
        step_lam = -(rx * a22 - a12 * ry) / det
        step_t = -(a11 * ry - rx * a21) / det
        # the map is piecewise smooth: halve a step that crosses a kink and
        # does not lower the residual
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
            s1, s2 = new_lam - lam, new_t - horizon
            norm = s1 * s1 + s2 * s2
            if norm > 0.0:
                e1 = (new.X - member.X) - (a11 * s1 + a12 * s2)
                e2 = (new.Y - member.Y) - (a21 * s1 + a22 * s2)
                jacobian = [a11 + e1 * s1 / norm, a12 + e1 * s2 / norm,
                            a21 + e2 * s1 / norm, a22 + e2 * s2 / norm]
        lam, horizon, member = new_lam, new_t, new
    return None


def _arc_nested(arc, t_face, dx, dy, scale):
    """Return the least T >= t_face of the dual condition, by nested monotone roots."""
    tol = tolerances.NEWTON * scale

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


def _arc_solution(arc, t_face, end, dx, dy, scale):
    """
    Return the least T >= t_face where the arc family reaches (D_x, D_y), and the path.

    Broyden's method on (lambda, T) from a secant guess of lambda between
    ``end`` (the member that ends the binding face at t_face) and the other
    end of the arc; should it fail, Newton's method from the member of the
    inner root at t_face, and should that fail, nested monotone roots (the
    dual condition of the module docstring, 3) find T, and the inner root
    the member.
    """
    # the other end of the arc at t_face and a secant guess of lambda between
    other = arc.member(1.0 - end.lam, t_face)
    low, high = (end, other) if end.lam == 0.0 else (other, end)
    if low.X != high.X:
        guess = min(max((low.X - dx) / (low.X - high.X), 0.05), 0.95)
        start = arc.member(guess, t_face)
        for _ in range(4):
            if start.case is not None and start.case[2] != 'N':
                break
            # x_L is the member of a range of lambda (a corner of the arc):
            # start away from the end it shares, where the member moves
            toward = other if start.X == end.X else end
            guess = 0.5 * (guess + toward.lam)
            start = arc.member(guess, t_face)
        found = _arc_newton(arc, t_face, start, dx, dy, scale, broyden=True)
        if found is not None:
            return found.T, arc.path(found)
    value, member, other = _arc_dual(arc, t_face, dx, dy, scale)
    if value < -tolerances.NEWTON * scale:
        found = _arc_newton(arc, t_face, member, dx, dy, scale)
        if found is not None:
            return found.T, arc.path(found)
        horizon = _arc_nested(arc, t_face, dx, dy, scale)
        _, member, other = _arc_dual(arc, horizon, dx, dy, scale)
    path = arc.path(member)
    if other is not member and member.X != other.X:
        alpha = (dx - member.X) / (other.X - member.X)
        path = _blend(path, arc.path(other), min(max(alpha, 0.0), 1.0))
    return member.T, path


# ---------------------------------------------------------------------------
# The solver in dimensionless variables


#: Support profiles of Q_T(t): name -> (index in FACES, sign): U = max u,
#: Z = max z, W = max (u - z), and the minima u_low, z_low, w_low.
_PROFILES = {'U': (0, 1.0), 'Z': (1, 1.0), 'w_low': (2, -1.0), 'u_low': (3, -1.0),
             'z_low': (4, -1.0), 'W': (5, 1.0)}


def _face_of(f, m, b, c, u0, z0):
    """Return the lines of face f of FACES: those of f - 3 for the start -v0 when f >= 3."""
    sign = 1.0 if f < 3 else -1.0
    return _face_lines(f % 3, m, b, c, sign * u0, sign * z0)


def _vertex(cone, profile):
    """
    Return the vertex path of Q_T(t) in a cone between two consecutive normals.

    It is the intersection of the two support lines (module docstring, 2);
    the cones are numbered as the normals of FACES that begin them, and
    ``profile(name)`` gives the knots of a support profile (_PROFILES).
    """
    if cone == 0:                                 # psi and phi2: (U, Z)
        return _path(profile('U'), profile('Z'))
    if cone == 1:                                 # phi2 and -phi1: z - u = -w_low
        z = profile('Z')
        return _path(_combine(z, profile('w_low'), 1.0), z)
    if cone == 2:                                 # -phi1 and -psi
        u = profile('u_low')
        return _path(u, _combine(u, profile('w_low'), -1.0))
    if cone == 3:                                 # -psi and -phi2
        return _path(profile('u_low'), profile('z_low'))
    if cone == 4:                                 # -phi2 and phi1: u - z = W
        z = profile('z_low')
        return _path(_combine(z, profile('W'), 1.0), z)
    u = profile('U')                              # phi1 and psi
    return _path(u, _combine(u, profile('W'), -1.0))


def _profiles(m, b, c, u0, z0, horizon, known):
    """
    Return profile(name) -> knots of that support profile at T, computed once each.

    ``known`` maps FACES indices to their envelope segments at this T.
    """
    cache = {}

    def profile(name):
        f, sign = _PROFILES[name]
        if f not in cache:
            cache[f] = _support_profile(_face_of(f, m, b, c, u0, z0), horizon, known.get(f))
        ts, vs = cache[f]
        return (ts, vs) if sign > 0.0 else (ts, [-v for v in vs])
    return profile


def _cone_is_arc(m, cone):
    """Return whether the cone between normals (cone, cone + 1) is cut off by an arc."""
    if m > 1.0:
        return cone in (5, 2)        # between phi1 and psi, and its opposite
    if m < 1.0:
        return cone in (1, 4)        # between phi2 and -phi1, and its opposite
    return False


def _arc_for(m, b, c, u0, z0, cone):
    """Return the _Arc of a cut-off cone and the sign that maps it to A+."""
    if cone in (5, 1):
        return _Arc(m, b, c, u0, z0), 1.0
    return _Arc(m, b, c, -u0, -z0), -1.0


def _solve(m, b, c, u0, z0, du, dz):
    """
    Return the minimum time T and an optimal velocity path from v0 to rest with int v = D.

    Returns (T, critical, _Path) in dimensionless units (module docstring).
    """
    if u0 == 0.0 and z0 == 0.0 and du == 0.0 and dz == 0.0:
        return 0.0, 'rest', None
    t_stop = max(abs(u0) / m, abs(z0))
    t_low = max(_double_integrator_time(u0, m, du), _double_integrator_time(z0, 1.0, dz),
                t_stop)
    t_face = t_low
    size = abs(du) + abs(dz) + (b + c) * t_low + 1e-300
    # braking to rest along the straight line, then resting, is admissible for
    # every T >= t_stop: no face n with n.D <= n.p_stop can bind
    stop_u, stop_z = 0.5 * u0 * t_stop, 0.5 * z0 * t_stop
    binding, least = 0, math.inf
    known = {}                                    # envelope segments at t_face
    for f in range(6):
        normal = FACES[f][1]
        target = normal[0] * du + normal[1] * dz
        if target - (normal[0] * stop_u + normal[1] * stop_z) < -tolerances.FACE * size:
            continue
        lines = _face_of(f, m, b, c, u0, z0)
        value, _, segments = _face_value(lines, t_face)
        slack = (value - target) / size
        if slack < -tolerances.NEWTON:
            # F_f is non-decreasing in T: a larger T only adds slack to the
            # faces already seen, so one pass gives the largest face bound
            t_face, segments = _face_bound(lines, target, t_face, size)
            known = {}
            binding, least = f, -math.inf
        elif slack < least:
            binding, least = f, slack
        known[f] = segments
    # of two opposite normals one has n.(D - p_stop) >= 0: binding is set
    scale = abs(du) + abs(dz) + (b + c) * t_face + 1e-300
    # the binding face runs from the vertex of cone (binding - 1) to that of cone binding
    profile = _profiles(m, b, c, u0, z0, t_face, known)
    ends = []
    for cone in ((binding - 1) % 6, binding):
        if _cone_is_arc(m, cone):
            arc, sign = _arc_for(m, b, c, u0, z0, cone)
            # A+ meets its leader's face (psi for M > 1, phi2 for M < 1) at
            # lambda = 0 and the phi1 face at lambda = 1
            member = arc.member(0.0 if binding % 3 in (0, 1) else 1.0, t_face)
            end = arc.path(member)
            ends.append((end.negated() if sign < 0.0 else end, (arc, sign, member)))
        else:
            ends.append((_vertex(cone, profile), None))
    (first, first_arc), (second, second_arc) = ends
    # along the face from its first end to its second the tangent (-n2, n1)
    # grows (even when the two ends coincide)
    normal = FACES[binding][1]
    tangent = (-normal[1], normal[0])

    def along(path):
        shift = path.displacement()
        return tangent[0] * shift[0] + tangent[1] * shift[1]
    target_t = tangent[0] * du + tangent[1] * dz
    t_first, t_second = along(first), along(second)
    slack = tolerances.FACE * scale
    arc_info = None
    if target_t < t_first - slack and first_arc is not None:
        arc_info = first_arc
    elif target_t > t_second + slack and second_arc is not None:
        arc_info = second_arc
    if arc_info is None:
        width = t_second - t_first
        alpha = (target_t - t_first) / width if width > 0.0 else 0.0
        path = _blend(first, second, min(max(alpha, 0.0), 1.0))
        return t_face, FACES[binding][0], path
    arc, sign, end = arc_info
    if arc.tracker_is_z:
        dx, dy = sign * dz, sign * du
    else:
        dx, dy = sign * du, sign * dz
    horizon, path = _arc_solution(arc, t_face, end, dx, dy, scale)
    return horizon, 'arc', path.negated() if sign < 0.0 else path


def _controls(path, m):
    """Return the segment bounds and (M1, M2) = (u', z') of a path, merged, clipped (2.7)."""
    ts, us, zs = path.ts, path.us, path.zs
    horizon = ts[-1]
    eps = tolerances.SEGMENT * horizon
    kept = [0]
    for i in range(1, len(ts) - 1):
        if ts[i] - ts[kept[-1]] >= eps and horizon - ts[i] >= eps:
            kept.append(i)
    kept.append(len(ts) - 1)
    bounds, controls = [0.0], []
    for a, b in zip(kept, kept[1:]):
        h = ts[b] - ts[a]
        m1 = min(max((us[b] - us[a]) / h, -m), m)
        m2 = min(max((zs[b] - zs[a]) / h, -1.0), 1.0)
        if controls and (abs(m1 - controls[-1][0]) <= tolerances.SWITCH * m
                         and abs(m2 - controls[-1][1]) <= tolerances.SWITCH):
            bounds[-1] = ts[b]
            continue
        controls.append((m1, m2))
        bounds.append(ts[b])
    bounds[-1] = horizon
    return bounds, controls


# ---------------------------------------------------------------------------
# Public plans


#: The plans of this module (one class for every minimum-time plan, motion.py).
MovingStartPlan = TimeOptimalPlan


def plan_from_state(parameters, start, start_velocity, target):
    """
    Plan the minimum-time motion from ``start`` moving at ``start_velocity`` to ``target``.

    Angles in rad, velocities in rad/s (paper's phi); the target is reached
    at rest. Returns a :class:`MovingStartPlan`; both torque limits (2.4)
    and both velocity limits (2.5) hold at every instant. The start velocity
    is checked by :func:`check_start_velocity`.
    """
    start = check_configuration('start', start)
    target = check_configuration('target', target)
    velocity = check_start_velocity(parameters, start_velocity)
    p = parameters
    u0, z0, du, dz = _dimensionless(p, start, velocity, target)
    t_unc = max(_double_integrator_time(u0, p.M, du),
                _double_integrator_time(z0, 1.0, dz)) * p.time_scale
    T, critical, path = _solve(p.M, p.I2 * p.a2, p.J * p.a1, u0, z0, du, dz)
    if path is None:
        return TimeOptimalPlan(p, start, velocity, target, 0.0, True, 'rest',
                               {'M1': (), 'M2': ()}, {'M1': (0.0,), 'M2': (0.0,)}, 0, 0.0,
                               at_rest(start))
    bounds, controls = _controls(path, p.M)
    motion, end_error = integrate(p, start, bounds, controls, start_velocity=velocity,
                                  target=target)
    reach = 1.0 + abs(target[0] - start[0]) + abs(target[1] - start[1]) + (
        p.max_velocity1 + p.max_velocity2) * motion.T
    if end_error > tolerances.END_STATE * reach:
        raise RuntimeError(f'moving_start: the plan ends {end_error:.3g} from the target '
                           f'(start {start}, velocity {velocity}, target {target})')
    switching, values = motion.switching((p.max_torque1, p.max_torque2))
    count = len(switching['M1']) + len(switching['M2'])
    attainable = abs(motion.T - t_unc) <= tolerances.ATTAINABLE * max(t_unc, motion.T)
    return TimeOptimalPlan(p, start, velocity, target, t_unc, attainable, critical,
                           switching, values, count, end_error, motion)


@dataclass(frozen=True)
class StopPlan:
    """
    The minimum-time stop from a moving state, to rest anywhere (SI units).

    ``motion``: one segment of constant torques braking along the straight
    line in the velocity plane; ``T`` its duration (s); ``final_position``
    where the arm comes to rest (rad, paper's phi).
    """

    parameters: object
    start: tuple
    start_velocity: tuple
    final_position: tuple
    motion: Motion

    @property
    def T(self):
        return self.motion.T


def plan_stop(parameters, start, start_velocity):
    """
    Plan the minimum-time stop from ``start`` moving at ``start_velocity``.

    Each decoupled coordinate alone needs |u0| / M and |z0| to stop (2.10),
    so no stop is faster than T = max(|u0| / M, |z0|); braking along the
    straight line from v0 to 0 takes exactly T with torques within the box
    and stays in the velocity parallelogram P by convexity (2.11): it is a
    minimum-time stop (proved). Returns a :class:`StopPlan`.
    """
    start = check_configuration('start', start)
    velocity = check_start_velocity(parameters, start_velocity)
    p = parameters
    u0, z0, _, _ = _dimensionless(p, start, velocity, start)
    T = max(abs(u0) / p.M, abs(z0))
    if T == 0.0:
        return StopPlan(p, start, velocity, start, at_rest(start))
    motion, _ = integrate(p, start, (0.0, T), ((-u0 / T, -z0 / T),),
                          start_velocity=velocity)
    return StopPlan(p, start, velocity, motion.end, motion)
