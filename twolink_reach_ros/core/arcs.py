"""
The arcs of the reachable set of displacements: a family of extremal paths (no ROS).

In one pair of opposite cones between the faces (:mod:`faces`) the vertex
of Q_T(t) slews too fast: between the psi and phi1 normals when M > 1 (z
would follow u at rate M), between the phi2 and phi1 normals when M < 1 (u
would follow z at rate 1). There the reachable set is cut off by an arc,
and the face next to it ends at the arc's end.

In such a cone (:class:`Arc`) the leading coordinate y (u for M > 1, z for
M < 1) is, given the tracking one x, pointwise at its largest:
y = min(G, x + c), G the leader's box profile. G is
min(u0 + M t, M (T - t)) for M > 1 and min(z0 + t, T - t, b) for M < 1.
This reduction is proved (the pointwise maximum is rate-admissible).

What remains is one-dimensional. For the direction lambda in [0, 1] of the
cone, maximise int min(G, x + c) - lambda x over paths x of rate
r = min(M, 1) from x0 to 0, between the floor -d and the cap. For M > 1,
d = b and the cap is b; for M < 1, d = b + c and the cap is the plateau
b - c of g = G - c, above which u gains nothing.

The optimal paths are taken from the maximum principle. This family is
derived, not proved: it rests on the costate argument that follows, and is
checked against the linear program's support functions and minimum times
in the tests. The costate rises at rate lambda where x > g, falls at rate
1 - lambda where x < g and vanishes on holds, and x follows its sign. The
set {x < g} is one interval [t1, t2] (x - g is quasi-convex). So x falls
and/or rises before t1, rises and/or falls inside, and falls and/or rises
after t2, with matching signs.

Every such path is one of the cases of :meth:`Arc._solve_case`: a left turn
ra, a top (a peak or a hold at the cap, or none) and a right turn fb
(the LEFT_, TOP_ and RIGHT_ codes below). The costate's zeros give two
equations, linear in the crossings t1, t2 (m1, m2 the ends of the top):

    lambda (t1 - ra) = (1 - lambda) (m1 - t1),
    lambda (fb - t2) = (1 - lambda) (t2 - m2),

or sign conditions where a turn is pinned. The member of lambda gives the
support value h_T(lambda) = Y - lambda X (X = int x, Y = int y); at
lambda = 0 and 1 it is the end of the faces next to the arc.
:mod:`minimum_time` solves for the member that reaches a target.

From rest these members are the family that :mod:`batch` integrates with
numpy, parametrised by their turn. Every function here is dimensionless.
The module is plain Python; make venv also compiles it with the C types of
arcs.pxd (Cython, :mod:`kernel`).
"""

from __future__ import annotations

import math
from types import ModuleType

from twolink_reach_ros.core import kernel, paths, tolerances

# The cases of a member, named for how the tracker x moves. The values are
# distinct, so that a code of one kind never passes for one of another.
# Left: how x leaves x0 and turns to rise at ra.
LEFT_TURN = 0               # falls from x0 and turns at ra
LEFT_FLOOR = 1              # falls to the floor -depth and holds it until ra
LEFT_RISE = 2               # rises at once (ra = 0)
LEFT_ONTO_CAP = 3           # falls onto the cap from above it (M < 1)
LEFT_DEFICIT = 4            # the lowest path, the deficit on its fall (no top)
# Right: how x turns at fb after its fall and returns to rest at T.
RIGHT_TURN = 5              # falls until fb, then rises to rest
RIGHT_FLOOR = 6             # falls to the floor at fb and holds it, then rises to rest
RIGHT_REST = 7              # falls to rest at T (fb = T)
RIGHT_FROM_CAP = 8          # rises from the cap to rest at T (M < 1)
RIGHT_DEFICIT = 9           # the lowest path, the deficit on its final rise (no top)
# Top: what x does between its rise and its fall.
TOP_PEAK = 10               # a peak
TOP_CAP = 11                # a hold at the cap
TOP_NONE = 12               # none: the lowest path (LEFT_DEFICIT, RIGHT_DEFICIT)

#: The cases of Arc._solve_case (left, right, top), in the order they are tried.
ARC_CASES = (tuple((left, right, top) for top in (TOP_PEAK, TOP_CAP)
                   for left in (LEFT_TURN, LEFT_FLOOR, LEFT_RISE)
                   + ((LEFT_ONTO_CAP,) if top == TOP_CAP else ())
                   for right in (RIGHT_TURN, RIGHT_FLOOR, RIGHT_REST)
                   + ((RIGHT_FROM_CAP,) if top == TOP_CAP else ()))
             + tuple((LEFT_DEFICIT, right, TOP_NONE)
                     for right in (RIGHT_TURN, RIGHT_FLOOR, RIGHT_REST))
             + tuple((left, RIGHT_DEFICIT, TOP_NONE)
                     for left in (LEFT_TURN, LEFT_FLOOR, LEFT_RISE)))
# the same numbers by column, for the loops (C-typed tuples in the kernel)
_CASE_LEFT = tuple(case[0] for case in ARC_CASES)
_CASE_RIGHT = tuple(case[1] for case in ARC_CASES)
_CASE_TOP = tuple(case[2] for case in ARC_CASES)
_CASE_COUNT = len(ARC_CASES)

_INF = math.inf
#: Whether this module runs compiled (kernel.py): its fixed arrays are then C
#: arrays, which need no list to start from.
_COMPILED = not __file__.endswith('.py')
_ARC_CASE = tolerances.ARC_CASE


def cone_is_arc(m: float, cone: int) -> bool:
    """Return whether the cone between normals (cone, cone + 1) is cut off by an arc."""
    if m > 1.0:
        return cone == 5 or cone == 2       # between phi1 and psi, and its opposite
    if m < 1.0:
        return cone == 1 or cone == 4       # between phi2 and -phi1, and its opposite
    return False


# ---------------------------------------------------------------------------
# Piecewise-linear functions as knots (ts, vs)


def _resample(ts: list[float], vs: list[float], grid: list[float]) -> list[float]:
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


def _integral(ts: list[float], vs: list[float], n: int) -> float:
    """Return the exact integral of the PL function of n knots (trapezoids)."""
    total = 0.0
    for i in range(n - 1):
        total += (vs[i] + vs[i + 1]) * (ts[i + 1] - ts[i])
    return 0.5 * total


def _knot_integral(ts: list[float], vs: list[float]) -> float:
    """Return the exact integral of the PL function of the knot lists (ts, vs)."""
    total = 0.0
    for i in range(len(ts) - 1):
        total += (vs[i] + vs[i + 1]) * (ts[i + 1] - ts[i])
    return 0.5 * total


def _partial_integral(ts: list[float], vs: list[float], n: int, low: float,
                      high: float) -> float:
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


def _between(t0: float, v0: float, t1: float, v1: float, t: float) -> float:
    """Return the value at t of the line through (t0, v0) and (t1, v1), clamped to them."""
    if t <= t0:
        return v0
    if t >= t1:
        return v1
    return v0 + (v1 - v0) * (t - t0) / (t1 - t0)


# ---------------------------------------------------------------------------
# The family


class Trial:
    """
    The unknowns of the case being tried, as Arc._solve_case leaves them for Arc._check.

    ``ra``, ``fb`` the left and right turns, ``pa``, ``pb`` the lines
    x = P_a + r t of the rise and x = P_b - r t of the fall, ``t1``, ``t2``
    the crossings of g. Scratch: one per Arc, written again for every case.
    """

    def __init__(self) -> None:
        self.ra = self.fb = self.pa = self.pb = self.t1 = self.t2 = 0.0


class Member:
    """
    One path of the arc family: its case, turns, crossings and displacements.

    ``case`` indexes ARC_CASES (-1: the lowest path, no deficit); ``ra``,
    ``fb``, ``pa``, ``pb``, ``t1``, ``t2`` as in :class:`Trial`, ``m1``,
    ``m2`` the ends of the top; ``X`` = int x and ``Y`` = int y.
    """

    def __init__(self, lam: float, horizon: float, case: int) -> None:
        self.lam = lam
        self.T = horizon
        self.case = case
        self.ra = self.fb = self.pa = self.pb = 0.0
        self.t1 = self.t2 = self.m1 = self.m2 = 0.0
        self.X = self.Y = 0.0

    @property
    def has_top(self) -> bool:
        """Return whether the member has a peak or a hold at the cap (not the lowest path)."""
        return self.case >= 0 and _CASE_TOP[self.case] != TOP_NONE


class Arc:
    """
    The arc family of the cone A+ (next to +psi when M > 1, to +phi2 when M < 1).

    The tracker x (z when M > 1, u when M < 1) moves at rate r = min(M, 1)
    between the floor -depth and the cap; the leader y = min(G, x + c)
    follows it, G its box profile; g = G - c (module docstring). The
    opposite cone A- is this one for the start (-u0, -z0), negated.
    """

    def __init__(self, m: float, b: float, c: float, u0: float, z0: float) -> None:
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
        #: the case that succeeded last, tried first next time
        self.hint = -1
        # the leader's knots at the last T (_leader)
        if not _COMPILED:                       # (C arrays need no lists)
            self.gt = [0.0] * 4
            self.gv = [0.0] * 4
        self.gn = 0
        self.rise_end = self.fall_start = 0.0
        self.trial = Trial()

    def _leader(self, horizon: float) -> None:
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

    def leader(self, horizon: float) -> tuple[list[float], list[float], float, float]:
        """Return the knots (ts, vs) of G on [0, T] and the ends of g's rising, falling sides."""
        self._leader(horizon)
        n = self.gn
        return ([self.gt[i] for i in range(n)], [self.gv[i] for i in range(n)],
                self.rise_end, self.fall_start)

    def lowest(self, horizon: float) -> tuple[list[float], list[float]]:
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

    def _solve_case(self, left: int, right: int, top: int, lam: float,
                    horizon: float) -> bool:
        """
        Solve one case from its costate equations into the trial; return False if singular.

        The rising line x = P_a + r t leaves the left turn ra and meets g's
        rising side at t1; the falling line x = P_b - r t meets g's falling
        side at t2 and enters the right turn fb (the LEFT_ and RIGHT_ codes of
        the module). The unknowns are the crossings: P_a = g0 + k t1 and
        P_b = q - k t2 (q = sg T - c). So every turn is affine in (t1, t2),
        with coefficients of order one however close M is to 1.
        """
        trial = self.trial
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
        if top == TOP_NONE:
            if left == LEFT_DEFICIT:
                # the lowest path x_L, the deficit on its fall
                if right == RIGHT_TURN:
                    trial.fb = 0.5 * (x0 + r * horizon) / r
                elif right == RIGHT_FLOOR:
                    trial.fb = (x0 + depth) / r
                else:
                    trial.fb = horizon
                trial.ra = 0.0
                trial.pa = trial.pb = x0
                trial.t1 = (x0 - g0) / (sg + r)
                trial.t2 = (q - x0) / k
                return True
            # the lowest path x_L, the deficit on its final rise
            if left == LEFT_TURN:
                trial.ra = 0.5 * (x0 + r * horizon) / r
            elif left == LEFT_FLOOR:
                trial.ra = horizon - depth / r
            else:
                trial.ra = 0.0
            trial.fb = horizon
            trial.pa = -r * horizon
            trial.pb = r * horizon
            trial.t1 = (trial.pa - g0) / k
            trial.t2 = horizon - c / (sg + r)
            return True
        # left turn ra = a0 + a1 t1, right turn fb = b0 + b2 t2
        a0 = a1 = b0 = b2 = 0.0
        if left == LEFT_TURN:
            a0 = (x0 - g0) / (2.0 * r)                          # P_a = x0 - 2 r ra
            a1 = -k / (2.0 * r)
        elif left == LEFT_FLOOR:
            a0 = (-depth - g0) / r                              # P_a = -depth - r ra
            a1 = -k / r
        if right == RIGHT_TURN:
            b0 = (q + r * horizon) / (2.0 * r)                  # P_b = 2 r fb - r T
            b2 = -k / (2.0 * r)
        elif right == RIGHT_FLOOR:
            b0 = (q + depth) / r                                # P_b = r fb - depth
            b2 = -k / r
        t1 = t2 = 0.0
        known1 = known2 = False
        if left == LEFT_RISE:
            t1 = (x0 - g0) / k
            known1 = True
        elif left == LEFT_ONTO_CAP:
            t1 = (x0 - cap) / r                                 # onto the cap: t1 = m1
            known1 = True
        if right == RIGHT_REST:
            t2 = (q - r * horizon) / k
            known2 = True
        elif right == RIGHT_FROM_CAP:
            t2 = horizon + cap / r                              # from the cap: t2 = m2
            known2 = True
        if top == TOP_CAP:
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
            if left == LEFT_RISE:
                pa0, pa1 = x0, 0.0
            else:
                pa0, pa1 = g0, k
            if right == RIGHT_REST:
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
        if left == LEFT_RISE or left == LEFT_ONTO_CAP:
            trial.ra = 0.0
            trial.pa = x0
        else:
            trial.ra = a0 + a1 * t1
            trial.pa = g0 + k * t1
        if right == RIGHT_REST or right == RIGHT_FROM_CAP:
            trial.fb = horizon
            trial.pb = r * horizon
        else:
            trial.fb = b0 + b2 * t2
            trial.pb = q - k * t2
        trial.t1 = t1
        trial.t2 = t2
        return True

    def _check(self, case: int, lam: float, horizon: float) -> Member | None:
        """
        Return the member of the solved case if it meets every condition of its case, or None.

        The conditions: the turns lie in their ranges (a fall reaches -depth
        only after th, a hold ends at th2 at the latest); the order is
        ra <= t1 <= m1 <= m2 <= t2 <= fb; the crossing t1 is on the rising
        and t2 on the falling side of g (or on its plateau for the deficit
        and cap cases). Where a turn is pinned (LEFT_RISE, RIGHT_REST and
        the deficits), also the costate's sign.
        """
        left = _CASE_LEFT[case]
        right = _CASE_RIGHT[case]
        top = _CASE_TOP[case]
        trial = self.trial
        ra = trial.ra
        fb = trial.fb
        pa = trial.pa
        pb = trial.pb
        t1 = trial.t1
        t2 = trial.t2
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
        if left == LEFT_TURN and ra > th + eps or left == LEFT_FLOOR and ra < th - eps:
            return None
        th2 = horizon - depth / r
        if right == RIGHT_TURN and fb < th2 - eps or right == RIGHT_FLOOR and fb > th2 + eps:
            return None
        # crossings found by dividing by k = sg - r carry rounding times sg / k
        loose = eps * (1.0 + self.sg / self.k)
        mu = 1.0 - lam
        on_plateau0 = left == LEFT_ONTO_CAP
        on_plateau1 = right == RIGHT_FROM_CAP
        slack0 = loose if left == LEFT_RISE or right == RIGHT_DEFICIT else eps
        slack1 = loose if right == RIGHT_REST or left == LEFT_DEFICIT else eps
        if top == TOP_NONE:
            if left == LEFT_DEFICIT:
                if right == RIGHT_REST and abs(x0 - r * horizon) > eps * r:
                    return None
                if self.plateau and t1 > rise_end:
                    # still above g at its plateau: enters where x = b - c
                    t1 = (x0 - cap) / r
                    on_plateau0 = True
                if right != RIGHT_REST and mu * (t2 - t1) > lam * (fb - t2) + loose:
                    return None                # p(t1) <= 0: no rise before fb
                m1 = m2 = t1
            else:
                if left == LEFT_RISE and abs(x0 + r * horizon) > eps * r:
                    return None
                if self.plateau and t2 < fall_start:
                    # above g's plateau before it ends: leaves where x = b - c
                    t2 = horizon + cap / r
                    on_plateau1 = True
                if left != LEFT_RISE and mu * (t2 - t1) > lam * (t1 - ra) + loose:
                    return None                # p(t2) >= 0: no fall after ra
                m1 = m2 = t2
            if on_plateau0 and not rise_end - eps <= t1 <= fall_start + eps:
                return None
            if on_plateau1 and not rise_end - eps <= t2 <= fall_start + eps:
                return None
        elif top == TOP_PEAK:
            if 0.5 * (pa + pb) > cap + eps * r:
                return None
            m1 = m2 = (pb - pa) / (2.0 * r)
        else:
            m1 = (x0 - cap) / r if left == LEFT_ONTO_CAP else (cap - pa) / r
            m2 = horizon + cap / r if right == RIGHT_FROM_CAP else (pb - cap) / r
            if left == LEFT_ONTO_CAP and (x0 <= cap or m1 < rise_end - eps):
                return None                    # x0 above the cap, onto it on the plateau
            if right == RIGHT_FROM_CAP and (cap >= 0.0 or m2 > fall_start + eps):
                return None                    # from the cap below 0, on the plateau
            if m1 > m2 + eps:
                return None
        if top != TOP_NONE:
            if left == LEFT_RISE and lam * t1 - mu * (m1 - t1) > slack0:
                return None                    # the costate at 0 would be < 0
            if right == RIGHT_REST and lam * (horizon - t2) - mu * (t2 - m2) > slack1:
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

    def member(self, lam: float, horizon: float) -> Member:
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

    def _fallback(self, lam: float, horizon: float) -> Member:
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

    def _finish(self, member: Member) -> None:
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

    def _tracker(self, member: Member, ts: list[float], xs: list[float]) -> int:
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
        if left == LEFT_TURN:
            ts[n] = ra
            xs[n] = x0 - r * ra
            n += 1
        elif left == LEFT_FLOOR:
            ts[n] = (x0 + depth) / r
            xs[n] = -depth
            ts[n + 1] = ra
            xs[n + 1] = -depth
            n += 2
        if top == TOP_PEAK:
            ts[n] = member.m1
            xs[n] = 0.5 * (member.pa + member.pb)
            n += 1
        elif top == TOP_CAP:
            ts[n] = member.m1
            xs[n] = self.cap
            ts[n + 1] = member.m2
            xs[n + 1] = self.cap
            n += 2
        if right == RIGHT_TURN:
            ts[n] = fb
            xs[n] = -r * (horizon - fb)
            n += 1
        elif right == RIGHT_FLOOR:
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

    def path(self, member: Member) -> paths.Path:
        """Return the Path (rate form) of a member: x as built, y = min(G, x + c)."""
        if not _COMPILED:                       # (C arrays need no lists)
            ts = [0.0] * 16
            xs = [0.0] * 16
            knots = [0.0] * 24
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
        out = paths.Path()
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


def arc_for(m: float, b: float, c: float, u0: float, z0: float,
            cone: int) -> tuple[Arc, float]:
    """Return the Arc of a cut-off cone and the sign that maps it to A+."""
    if cone == 5 or cone == 1:
        return Arc(m, b, c, u0, z0), 1.0
    return Arc(m, b, c, -u0, -z0), -1.0


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL: ModuleType | None = kernel.load(globals(), (
    'cone_is_arc', 'Trial', 'Member', 'Arc', 'arc_for'))
