"""
The faces of the reachable set of displacements: exact lower bounds of the minimum time (no ROS).

In the variables of :mod:`minimum_time` the velocities a motion of
duration T can have at time t form the polygon
Q_T(t) = P & (v0 + t B) & ((T - t) B). Its edges have only the normals
+-(1, 0), +-(0, 1) and +-(1, -1) (psi, phi2, phi1), the six FACES.

For each normal n the maximum of n.v over Q_T(t) is the minimum of a few
lines in t (:func:`face_lines`). That pointwise maximiser is a
rate-admissible path (the slopes are checked in the docstring of
:func:`face_lines`), so the face value F_n(T), the integral of the maximum,
is exact (proved). F_n is piecewise quadratic and non-decreasing in T, and
every T with n.D > F_n(T) is too short: each face gives a lower bound of
the minimum time, found on the exact quadratic pieces of F_n
(:meth:`Face.bound`).

Between consecutive normals lie six cones. In four of them the vertex of
Q_T(t) is the intersection of the two support lines (:data:`VERTICES`) and
is rate-admissible, so the reachable set has a corner there whose
displacement is a combination of two face values. In the other two an arc
cuts the corner off (:mod:`arcs`).

Every function here is dimensionless. The module is plain Python; make venv
also compiles it with the C types of faces.pxd (Cython, :mod:`kernel`).
"""

from __future__ import annotations

import math
from types import ModuleType

from twolink_reach_ros.core import kernel, paths, tolerances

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

_INF = math.inf
#: Whether this module runs compiled (kernel.py): its fixed arrays are then C
#: arrays, which need no list to start from.
_COMPILED = not __file__.endswith('.py')
_NEWTON = tolerances.NEWTON
_TIME = tolerances.TIME


def face_lines(face: int, m: float, b: float, c: float, u0: float,
               z0: float) -> tuple[tuple[float, float, float], ...]:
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


def rest_profile(face: int, m: float, b: float, c: float) -> tuple[tuple[float, float], ...]:
    """
    Return the lines (a, s) of face 0, 1 or 2 from rest on the first half [0, T / 2].

    From rest Q_T(t) is symmetric about T / 2, and the lines that carry T
    (those of the return to rest) do not bind before T / 2. So the profile
    on the first half is the minimum of the others, a fixed concave function
    of t alone (:mod:`batch` integrates it with numpy).
    """
    return tuple((a, s) for a, s, tau in face_lines(face, m, b, c, 0.0, 0.0) if tau == 0.0)


class Face:
    """
    One face of FACES for one start: the lines of its support profile at any T.

    The lines are kept in the order of decreasing slope, so that the lower
    envelope at a given T is a monotone hull built in one pass. The hull of
    the last T is kept beside them (:meth:`_hull`).
    """

    def __init__(self, f: int, m: float, b: float, c: float, u0: float, z0: float) -> None:
        self._set(f, m, b, c, u0, z0)

    def _set(self, f: int, m: float, b: float, c: float, u0: float, z0: float) -> None:
        """Set the lines of face ``f`` for the start (u0, z0) (the constructor's work)."""
        self.n = 0
        self.count = 0
        self.first = self.second = 0.0
        if not _COMPILED:                       # (C arrays need no lists; at most 7 lines)
            self.ss = [0.0] * 7
            self.aa = [0.0] * 7
            self.tt = [0.0] * 7
            self.hs = [0.0] * 7
            self.ha = [0.0] * 7
            self.ht = [0.0] * 7
            self.hx = [0.0] * 7
            self.hd = [0.0] * 7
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

    def _put(self, a: float, s: float, tau: float) -> None:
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

    def _hull(self, horizon: float) -> None:
        """
        Set the lower envelope of the lines at T: ``count`` lines, each from where it takes over.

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
            if k > 0 and self.hs[k - 1] == s:
                if value >= self.ha[k - 1]:
                    continue                    # same slope, not lower
                k -= 1
            start = -_INF
            rate = 0.0
            while k > 0:
                gap = self.hs[k - 1] - s
                start = (value - self.ha[k - 1]) / gap
                if start <= self.hx[k - 1]:
                    k -= 1
                    start = -_INF
                else:
                    rate = (tau - self.ht[k - 1]) / gap
                    break
            self.hs[k] = s
            self.ha[k] = value
            self.ht[k] = tau
            self.hx[k] = start
            self.hd[k] = rate
            k += 1
        self.count = k

    def value(self, horizon: float) -> tuple[float, float, float]:
        """
        Return F(T) = int_0^T of the profile and its first two derivatives in T.

        The line that binds at t = T is zero there (Q_T(T) = {0}), so dF/dT
        is the sum of tau over the time each line binds. Within one
        structure of the envelope F is quadratic in T.
        """
        total = self.area(horizon)
        return total, self.first, self.second

    def area(self, horizon: float) -> float:
        """Return F(T) (value's first number; the derivatives are kept in first, second)."""
        self._hull(horizon)
        count = self.count
        total = first = second = 0.0
        for i in range(count):
            low = self.hx[i]
            d_low = self.hd[i]
            if low <= 0.0:
                low = 0.0
                d_low = 0.0
            if i + 1 < count and self.hx[i + 1] < horizon:
                high = self.hx[i + 1]
                d_high = self.hd[i + 1]
            else:
                high = horizon
                d_high = 1.0
            if high > low:
                # the value at the middle times the length: no cancellation of
                # squares of T (a far target has T ~ 1e9)
                total += (self.ha[i] + self.hs[i] * (0.5 * (low + high))) * (high - low)
                tau = self.ht[i]
                first += tau * (high - low)
                second += tau * (d_high - d_low)
        self.first = first
        self.second = second
        return total

    def profile(self, horizon: float, path: paths.Path) -> None:
        """Fill ``path`` with the support profile at T as a scalar rate function (u' only)."""
        self._hull(horizon)
        count = self.count
        path.n = 0
        last = 0.0
        for i in range(count):
            high = self.hx[i + 1] if i + 1 < count else horizon
            if high > horizon:
                high = horizon
            if high > last:
                path.append(high, self.hs[i], 0.0)
                last = high
        if path.n == 0:
            path.append(horizon, 0.0, 0.0)
        path.breaks[path.n] = horizon

    def bound(self, target: float, t_low: float, scale: float) -> float:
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


def make_face(f: int, m: float, b: float, c: float, u0: float, z0: float) -> Face:
    """Return Face(f, m, b, c, u0, z0); in the kernel without a Python call (no boxing)."""
    face = Face.__new__(Face)
    face._set(f, m, b, c, u0, z0)
    return face


def face_value(f: int, m: float, b: float, c: float, u0: float, z0: float,
               horizon: float) -> float:
    """Return F_f(T) = int_0^T max over Q_T(t) of n.v for face f of FACES."""
    return Face(f, m, b, c, u0, z0).area(horizon)


def vertex_displacement(m: float, b: float, c: float, u0: float, z0: float, cone: int,
                        horizon: float) -> tuple[float, float]:
    """Return int (u, z) of the vertex path of ``cone`` (VERTICES) at T: two face values."""
    (ua, ub), (za, zb) = VERTICES[cone]
    fa = face_value(cone, m, b, c, u0, z0, horizon)
    fb = face_value((cone + 1) % 6, m, b, c, u0, z0, horizon)
    return ua * fa + ub * fb, za * fa + zb * fb


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL: ModuleType | None = kernel.load(globals(), (
    'face_lines', 'rest_profile', 'Face', 'face_value', 'vertex_displacement'))
