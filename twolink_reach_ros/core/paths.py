"""
Velocity paths in rate form, and the torques of a path (no ROS).

The planner of :mod:`minimum_time` builds its optimal motions from pieces:
the support profiles of the faces (:mod:`faces`), the members of an arc
family (:mod:`arcs`) and weighted sums of them. Each piece is a
:class:`Path`: breaks 0 = t_0 < ... < t_n = T with the rates (u', z') on
each interval, the velocities following from the start's. :func:`controls`
turns a path into the segments and the dimensionless torques
(M1, M2) = (u', z') that a motion executes, and :func:`end_state`
integrates such segments exactly.

Every function here is dimensionless, in the variables of
:mod:`minimum_time`. The module is plain Python; make venv also compiles it
with the C types of paths.pxd (Cython, :mod:`kernel`).
"""

from __future__ import annotations

import math
from types import ModuleType

from twolink_reach_ros.core import kernel, tolerances

#: The most intervals of a Path (a face's profile has at most 7, an arc
#: member's 13, a combination the sum of its parts').
CAPACITY = 64

_INF = math.inf
#: Whether this module runs compiled (kernel.py): its fixed arrays are then C
#: arrays, which need no list to start from.
_COMPILED = not __file__.endswith('.py')
_SEGMENT = tolerances.SEGMENT
_SWITCH = tolerances.SWITCH

#: One part of a weighted sum of paths (:func:`combine`): the path and the
#: weights (w_uu, w_uz, w_zu, w_zz) of its rates in the sum's u' and z'.
Part = tuple['Path', float, float, float, float]


class Path:
    """
    A velocity path in rate form: breaks 0 = t_0 < ... < t_n = T, (u', z') on each interval.

    Fixed arrays of CAPACITY intervals, so that building a path allocates
    nothing in the kernel.
    """

    def __init__(self) -> None:
        self.n = 0
        if not _COMPILED:                       # (C arrays need no lists)
            self.breaks = [0.0] * 65            # CAPACITY + 1
            self.ru = [0.0] * 64
            self.rz = [0.0] * 64

    def append(self, end: float, rate_u: float, rate_z: float) -> None:
        """Append the interval from the last break to ``end`` with these rates."""
        if self.n >= CAPACITY:
            raise RuntimeError('minimum_time: a path of more than 64 intervals')
        self.ru[self.n] = rate_u
        self.rz[self.n] = rate_z
        self.n += 1
        self.breaks[self.n] = end

    def lists(self) -> tuple[list[float], list[float], list[float]]:
        """Return (breaks, u' rates, z' rates) as lists."""
        n = self.n
        return ([self.breaks[i] for i in range(n + 1)], [self.ru[i] for i in range(n)],
                [self.rz[i] for i in range(n)])

    def negate(self) -> None:
        """Change the sign of every rate (the mirror path of the opposite start)."""
        for i in range(self.n):
            self.ru[i] = -self.ru[i]
            self.rz[i] = -self.rz[i]


def path_of(breaks: list[float], rates_u: list[float], rates_z: list[float]) -> Path:
    """Return the Path of the lists (breaks, u' rates, z' rates)."""
    path = Path()
    for i in range(len(rates_u)):
        path.append(breaks[i + 1], rates_u[i], rates_z[i])
    return path


def combine(parts: list[Part], horizon: float, out: Path) -> None:
    """
    Fill ``out`` with a weighted sum of paths, on the union of their breaks.

    ``parts``: at most four Parts of the same horizon. On each interval u' is
    the sum of w_uu u'_k + w_uz z'_k over the parts, and z' the sum of
    w_zu u'_k + w_zz z'_k (a scalar profile has its rate in u').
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


def blend(first: Path, second: Path, alpha: float) -> Path:
    """Return (1 - alpha) first + alpha second of two paths: admissible by convexity."""
    out = Path()
    beta = 1.0 - alpha
    combine([(first, beta, 0.0, 0.0, beta), (second, alpha, 0.0, 0.0, alpha)],
            first.breaks[first.n], out)
    return out


def controls(path: Path | tuple[list[float], list[float], list[float]], m: float,
             scale: float) -> tuple[list[float], list[tuple[float, float]]]:
    """
    Return the segment bounds and (M1, M2) = (u', z') of a path (lists or a Path), merged.

    ``path``: (breaks, u' rates, z' rates) or a Path. An interval shorter
    than rounding (tolerances.SEGMENT of T) joins a neighbour with their
    average rate. The velocity change is kept, and the displacement changes
    by |dv_a h_b - dv_b h_a| / 2, which must stay within tolerances.SEGMENT
    of ``scale`` (the motion's reach: |D| + v T). Else the interval stays a
    segment of its own: a very long motion keeps the short segments of its
    start and end. Equal neighbours (within tolerances.SWITCH) are one
    segment; rates are clipped to the box. The bounds are the path's own
    breaks.
    """
    if not isinstance(path, Path):
        path = path_of(path[0], path[1], path[2])
    return path_controls(path, m, scale)


def path_controls(path: Path, m: float,
                  scale: float) -> tuple[list[float], list[tuple[float, float]]]:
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
    out: list[tuple[float, float]] = []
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


def end_state(u0: float, z0: float, bounds: list[float],
              rates: list[tuple[float, float]]) -> tuple[float, float, float, float]:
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


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL: ModuleType | None = kernel.load(globals(), ('Path', 'controls', 'end_state'))
