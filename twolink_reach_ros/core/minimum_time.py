"""
The minimum time under the torque and the velocity limits, from any state (no ROS).

The one scalar planner of the package: the rest-to-rest plans outside R(M*)
(:mod:`velocity_limited`), the plans from a moving start (:mod:`moving_start`)
and the per-target fallback of the batch (:mod:`batch`, which shares its
geometry) all come from :func:`solve`.

In the dimensionless variables (2.6) write ``u = psi' = J phi1' + I2 phi2'``
and ``z = I2 phi2'``: then ``u' = M1`` and ``z' = M2`` (2.7). The torque
limits (2.10) are the box B = [-M, M] x [-1, 1] of rates, and the velocity
limits (2.11) the parallelogram P = {|z| <= b = I2 a2, |u - z| <= c = J a1}
(phi1' = (u - z) / J). The start velocity v0 = (u0, z0) lies in P (zero
from rest). The target is reached at rest with the displacements
int u = D_u = Delta psi and int z = D_z = I2 Delta phi2.

The method, for every positive M (M < 1, M = 1 and M > 1):

1. Feasibility is monotone in T (arrive, then rest), so the minimum time is
   the least T whose reachable set of displacements R_T holds D. R_T is
   convex. The velocities a motion of duration T can have at time t form
   Q_T(t) = P & (v0 + t B) & ((T - t) B): the straight line to any point of
   it is admissible, P being convex. The support function of R_T in a
   direction n is at most the integral over t of the maximum of n.v on
   Q_T(t), with equality where the pointwise maximiser is a rate-admissible
   path.
2. Faces (:mod:`faces`, proved). Each of the six normals of Q_T(t) gives an
   exact face value F_n(T) and so a lower bound of T. The largest face
   bound T_f leaves D on a face. If D lies between the face's two end
   motions, their convex combination (admissible by convexity) reaches it
   in T_f, which is then the minimum time. This is proved, given that the
   combination reaches D, which the end check states (a plan that misses
   raises).
3. Arcs (:mod:`arcs`, derived). In one pair of opposite cones an arc cuts
   R_T off, traced by a family of extremal paths whose member of the
   direction lambda gives the support value h_T(lambda). If D lies beyond
   the end of a face next to an arc, then by Lagrangian duality D is in R_T
   exactly when min over lambda of [h_T(lambda) + lambda D_x] >= D_y. The
   least such T is where the member reaches D: Broyden's and Newton's
   methods on (lambda, T) solve it to rounding, with nested monotone roots
   (lambda inside, T outside) as the fallback should both fail
   (:func:`_arc_solution`).

The paths of these motions are :class:`paths.Path` objects, and
:func:`paths.controls` turns them into torques. From rest the reachable
sets are symmetric in time: :mod:`batch` integrates the fixed face
profiles on [0, T / 2] (:func:`faces.rest_profile`) and the family's
members from rest with numpy.

The minimum-time stop (free final position) brakes along the straight line
from v0 to 0 in max(|u0| / M, |z0|): each coordinate alone needs that long,
and the line stays in P by convexity (proved).

Every function here is dimensionless; :mod:`moving_start` and
:mod:`velocity_limited` convert at the package's boundary. The module is
plain Python; make venv also compiles it with the C types of
minimum_time.pxd (Cython, :mod:`kernel`), and the compiled functions
replace these when they were built from this very source.
"""

from __future__ import annotations

from collections.abc import Callable
import math
from types import ModuleType

from twolink_reach_ros.core import arcs, faces, kernel, paths, tolerances

# the face normals and the vertices flat, for the solver's loops (C-typed
# tuples in the kernel)
_NORMAL_U = tuple(n[0] for _, n in faces.FACES)
_NORMAL_Z = tuple(n[1] for _, n in faces.FACES)
_VERTEX = tuple(w for (ua, ub), (za, zb) in faces.VERTICES for w in (ua, ub, za, zb))

_INF = math.inf
#: Whether this module runs compiled (kernel.py): its fixed arrays are then C
#: arrays, which need no list to start from.
_COMPILED = not __file__.endswith('.py')
# the tolerances the loops use, bound once (C doubles in the compiled kernel)
_NEWTON = tolerances.NEWTON
_TIME = tolerances.TIME
_FACE = tolerances.FACE
_FINITE_DIFFERENCE = tolerances.FINITE_DIFFERENCE


def double_integrator_time(v0: float, a: float, d: float) -> float:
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
# The arc solve: the least T where the family reaches the target (module docstring, 3)


def _secant_root(function: Callable[[float], float], low: float, high: float, f_low: float,
                 f_high: float, tol: float) -> tuple[float, float]:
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


def _arc_dual(arc: arcs.Arc, horizon: float, dx: float, dy: float,
              scale: float) -> tuple[float, arcs.Member, arcs.Member]:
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
    cache: dict[float, arcs.Member] = {}

    def excess(lam: float) -> float:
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


def _arc_newton(arc: arcs.Arc, t_face: float, member: arcs.Member, dx: float, dy: float,
                scale: float, broyden: bool) -> arcs.Member | None:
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


def _arc_nested(arc: arcs.Arc, t_face: float, dx: float, dy: float, scale: float) -> float:
    """Return the least T >= t_face of the dual condition, by nested monotone roots."""
    tol = _NEWTON * scale

    def gap(horizon: float) -> float:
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


def _arc_solution(arc: arcs.Arc, t_face: float, end: arcs.Member, dx: float, dy: float,
                  scale: float, methods: int,
                  with_path: bool = True) -> tuple[float, paths.Path | None]:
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
        path = paths.blend(path, arc.path(other), min(max(alpha, 0.0), 1.0))
    return member.T, path


# ---------------------------------------------------------------------------
# The solver


def solve(m: float, b: float, c: float, u0: float, z0: float, du: float, dz: float,
          arc_methods: int = ARC_METHODS
          ) -> tuple[float, str, tuple[list[float], list[float], list[float]] | None]:
    """
    Return the minimum time T and an optimal path from v0 = (u0, z0) to rest with int v = D.

    Returns (T, critical, path): critical is the name of the binding face
    ('psi', 'phi2', 'phi1'), 'arc' or 'rest' (no motion, path None). The
    path is in rate form (breaks 0 .. T, u' rates, z' rates: lists), all
    dimensionless (module docstring). ``arc_methods``: see _arc_solution.
    """
    T, critical, path = _solve(m, b, c, u0, z0, du, dz, arc_methods, True)
    return T, critical, None if path is None else path.lists()


def minimum_time(m: float, b: float, c: float, u0: float, z0: float, du: float,
                 dz: float) -> tuple[float, str]:
    """
    Return (T, critical) of :func:`solve` without building its path.

    The same computation to the last bit (the path is built after T is
    known), so T is also the last of :func:`plan`'s bounds; the batch's CSV
    takes T_v from here.
    """
    T, critical, _ = _solve(m, b, c, u0, z0, du, dz, ARC_METHODS, False)
    return T, critical


def rest_minimum_times(m: float, b: float, c: float, du: list[float],
                       dz: list[float]) -> tuple[list[float], list[str]]:
    """
    Return the lists of T and of critical of :func:`minimum_time` from rest, row by row.

    ``du``, ``dz``: lists of the displacements (the batch's rows). One call
    serves all of them, as the batch's loop runs faster in the kernel.
    """
    times = []
    names = []
    for i in range(len(du)):
        T, critical, _ = _solve(m, b, c, 0.0, 0.0, du[i], dz[i], ARC_METHODS, False)
        times.append(T)
        names.append(critical)
    return times, names


def plan(m: float, b: float, c: float, u0: float, z0: float, du: float, dz: float
         ) -> tuple[float, str, list[float], list[tuple[float, float]]]:
    """
    Return (T, critical, bounds, controls) of the minimum-time motion: solve, then controls.

    ``bounds`` are the segment boundaries (0 .. T) and ``controls`` the
    (M1, M2) = (u', z') of each segment, dimensionless: :func:`paths.controls`
    with the motion's reach 1 + |D| + (b + c) T. No motion has no segments.
    """
    T, critical, path = _solve(m, b, c, u0, z0, du, dz, ARC_METHODS, True)
    if path is None:
        return 0.0, critical, [0.0], []
    bounds, rates = paths.path_controls(path, m, 1.0 + abs(du) + abs(dz) + (b + c) * T)
    return T, critical, bounds, rates


def _solve(m: float, b: float, c: float, u0: float, z0: float, du: float, dz: float,
           arc_methods: int, with_path: bool) -> tuple[float, str, paths.Path | None]:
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
    face_of: list[faces.Face | None] = [None] * 6
    face_tol = _FACE * size
    newton = _NEWTON
    for f in range(6):
        nu = _NORMAL_U[f]
        nz = _NORMAL_Z[f]
        target = nu * du + nz * dz
        if target - (nu * stop_u + nz * stop_z) < -face_tol:
            continue
        face = faces.make_face(f, m, b, c, u0, z0)
        face_of[f] = face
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
        if face_of[f] is None:
            face_of[f] = faces.make_face(f, m, b, c, u0, z0)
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
    # the arc at each end of the binding face, if any: the arc, the sign that
    # maps its cone to A+, and the member that ends the face
    arc_at: list[tuple[arcs.Arc, float, arcs.Member] | None] = [None, None]
    for end in range(2):
        cone = (binding - 1 + end) % 6
        if arcs.cone_is_arc(m, cone):
            arc, sign = arcs.arc_for(m, b, c, u0, z0, cone)
            # A+ meets its leader's face (psi for M > 1, phi2 for M < 1) at
            # lambda = 0 and the phi1 face at lambda = 1
            member = arc.member(0.0 if binding % 3 in (0, 1) else 1.0, t_face)
            if arc.tracker_is_z:
                shift_u, shift_z = sign * member.Y, sign * member.X
            else:
                shift_u, shift_z = sign * member.X, sign * member.Y
            arc_at[end] = (arc, sign, member)
        else:
            fa, fb = cone, (cone + 1) % 6
            for f in (fa, fb):
                if not known[f]:
                    neighbour = face_of[f]
                    assert neighbour is not None    # (a neighbour of binding: made above)
                    values[f] = neighbour.area(t_face)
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
    if target_t < along[0] - slack and arc_at[0] is not None:
        arc_info = arc_at[0]
    elif target_t > along[1] + slack and arc_at[1] is not None:
        arc_info = arc_at[1]
    if arc_info is None:
        width = along[1] - along[0]
        alpha = (target_t - along[0]) / width if width > 0.0 else 0.0
        alpha = 0.0 if alpha < 0.0 else (1.0 if alpha > 1.0 else alpha)
        if not with_path:
            return t_face, faces.FACES[binding][0], None
        return (t_face, faces.FACES[binding][0],
                _face_path(t_face, binding, face_of, arc_at, alpha))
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


def _face_path(horizon: float, binding: int, face_of: list[faces.Face | None],
               arc_at: list[tuple[arcs.Arc, float, arcs.Member] | None],
               alpha: float) -> paths.Path:
    """Return (1 - alpha) first end + alpha second end of the binding face, as a Path."""
    parts: list[tuple[paths.Path, float, float, float, float]] = []
    for end in range(2):
        weight = alpha if end else 1.0 - alpha
        if weight == 0.0:
            continue
        ending = arc_at[end]
        if ending is not None:
            arc, sign, member = ending
            w = sign * weight
            parts.append((arc.path(member), w, 0.0, 0.0, w))
            continue
        cone = (binding - 1 + end) % 6
        (ua, ub), (za, zb) = faces.VERTICES[cone]
        for f, wu, wz in ((cone, ua, za), ((cone + 1) % 6, ub, zb)):
            if wu != 0.0 or wz != 0.0:
                face = face_of[f]
                assert face is not None             # (the faces of binding's cones)
                profile = paths.Path()
                face.profile(horizon, profile)
                parts.append((profile, weight * wu, 0.0, weight * wz, 0.0))
    out = paths.Path()
    paths.combine(parts, horizon, out)
    return out


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL: ModuleType | None = kernel.load(globals(), (
    'double_integrator_time', 'solve', 'minimum_time', 'rest_minimum_times', 'plan'))
