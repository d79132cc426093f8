"""
Direct transcription of the velocity-limited problem as a linear program.

A test helper, independent of the package's planner: it works in the
original link coordinates of (2.7) (not in psi), with the torques as the
unknowns. The horizon [0, T] is cut into ``n`` equal intervals with
constant dimensionless torques (M1_k, M2_k) on each, so the velocities are
piecewise linear with nodes v_k and the limits (2.10), (2.11) hold at every
instant exactly when they hold at the nodes. For a fixed T the program

    maximise r  subject to  (2.7), v_0 = w (the start velocity),
    |M1| <= M, |M2| <= 1, |phi1'_k| <= a1, |phi2'_k| <= a2, v_n = 0,
    phi(T) = p + r * (phi^T - p)

is solved with scipy.optimize.linprog (HiGHS). ``p`` is the displacement of
braking along the straight line from w to rest in the whole time T
(constant torques, on every grid; ``p = w T / 2``), feasible for every T at
least the stopping time; from rest p = 0 and the program is the classic
``phi(T) = r phi^T``. The reachable set is convex and contains p, so
r(T) >= 1 exactly when the target is reachable in time T on this grid; the
least such T is found by bisection (with a secant guess inside the
bracket). Grid controls are admissible, so the result is an upper bound of
the true minimum time that converges as n grows.

Variants: ``a1 = a2 = None`` drops the velocity limits (the problem of
section 3); :func:`stop_feasible` drops the final position (the stop);
:func:`support` maximises a direction of the displacement instead.
"""

import math

import numpy as np
from scipy.optimize import linprog
from scipy.sparse import coo_matrix


def _program(j1, i2, m, a1, a2, horizon, n, start_velocity):
    """Return the rows, bounds and layout shared by the programs (a dict)."""
    h = horizon / n
    w1, w2 = (float(start_velocity[0]), float(start_velocity[1]))
    # variables: M1[0:n], M2[0:n], v1[1:n], v2[1:n] (interior nodes), r
    i_m1, i_m2 = 0, n
    i_v1, i_v2 = 2 * n, 3 * n - 1
    i_r = 4 * n - 2
    rows, cols, vals, beq = [], [], [], []
    row = 0
    for k in range(n):
        # v1_{k+1} - v1_k - h (M1_k - M2_k) / J = 0   (2.7), v_0 = w, v_n = 0
        for (iv, w, terms) in ((i_v1, w1, ((i_m1, -h / j1), (i_m2, h / j1))),
                               (i_v2, w2, ((i_m2, -h / i2),))):
            if k + 1 < n:
                rows.append(row)
                cols.append(iv + k)
                vals.append(1.0)
            if k >= 1:
                rows.append(row)
                cols.append(iv + k - 1)
                vals.append(-1.0)
            for col, val in terms:
                rows.append(row)
                cols.append(col + k)
                vals.append(val)
            beq.append(w if k == 0 else 0.0)
            row += 1
    inf = None
    bound1 = (-a1, a1) if a1 is not None else (inf, inf)
    bound2 = (-a2, a2) if a2 is not None else (inf, inf)
    bounds = ([(-m, m)] * n + [(-1.0, 1.0)] * n + [bound1] * (n - 1)
              + [bound2] * (n - 1) + [(inf, inf)])
    return {'h': h, 'w': (w1, w2), 'i_v': (i_v1, i_v2), 'i_r': i_r, 'nvar': i_r + 1,
            'rows': rows, 'cols': cols, 'vals': vals, 'beq': beq, 'row': row,
            'bounds': bounds, 'i_m': (i_m1, i_m2)}


def _displacement_rows(lp, n):
    """Append the two rows sum_k h (v_k + v_{k+1}) / 2 (less the known v_0 part)."""
    rows, cols, vals = lp['rows'], lp['cols'], lp['vals']
    out = []
    for iv in lp['i_v']:
        for k in range(n - 1):
            rows.append(lp['row'])
            cols.append(iv + k)
            vals.append(lp['h'])
        out.append(lp['row'])
        lp['row'] += 1
    return out


def _solve(lp, c, beq):
    a_eq = coo_matrix((lp['vals'], (lp['rows'], lp['cols'])),
                      shape=(lp['row'], lp['nvar'])).tocsr()
    # HiGHS's presolve finds nothing to remove in these banded programs; without it the
    # same optimum comes in two thirds of the time
    res = linprog(c, A_eq=a_eq, b_eq=np.array(beq), bounds=lp['bounds'], method='highs',
                  options={'presolve': False})
    return res


def reach_ratio(j1, i2, m, a1, a2, d1, d2, horizon, n, full=False,
                start_velocity=(0.0, 0.0)):
    """
    Return the largest r with p + r (d - p) reachable at rest in time T on an n-grid.

    ``start_velocity`` (dimensionless link velocities) is w; p = w T / 2.
    Returns -inf when no grid control stops in time T. With ``full``, return
    (r, M1, M2, v1, v2): the torques per interval and the velocities at all
    n + 1 nodes.
    """
    lp = _program(j1, i2, m, a1, a2, horizon, n, start_velocity)
    w1, w2 = lp['w']
    p1, p2 = 0.5 * w1 * horizon, 0.5 * w2 * horizon
    r1, r2 = _displacement_rows(lp, n)
    rows, cols, vals = lp['rows'], lp['cols'], lp['vals']
    # h sum interior v - r (d - p) = p - h w / 2
    for row, d, p in ((r1, d1, p1), (r2, d2, p2)):
        rows.append(row)
        cols.append(lp['i_r'])
        vals.append(-(d - p))
    beq = lp['beq'] + [p1 - 0.5 * lp['h'] * w1, p2 - 0.5 * lp['h'] * w2]
    c = np.zeros(lp['nvar'])
    c[lp['i_r']] = -1.0
    res = _solve(lp, c, beq)
    if res.status == 2:
        return -math.inf if not full else (-math.inf, None, None, None, None)
    if res.status != 0:
        raise RuntimeError(f'linprog failed: {res.message}')
    x = res.x
    i_r = lp['i_r']
    if not full:
        return x[i_r]
    i_v1, i_v2 = lp['i_v']
    i_m1, i_m2 = lp['i_m']
    zero = np.zeros(1)
    return (x[i_r], x[i_m1:i_m1 + n], x[i_m2:i_m2 + n],
            np.concatenate(([w1], x[i_v1:i_v1 + n - 1], zero)),
            np.concatenate(([w2], x[i_v2:i_v2 + n - 1], zero)))


def support(j1, i2, m, a1, a2, direction, horizon, n, start_velocity=(0.0, 0.0)):
    """Return the max of direction . phi(T) over grid controls ending at rest (or -inf)."""
    lp = _program(j1, i2, m, a1, a2, horizon, n, start_velocity)
    w1, w2 = lp['w']
    h = lp['h']
    c = np.zeros(lp['nvar'])
    i_v1, i_v2 = lp['i_v']
    c[i_v1:i_v1 + n - 1] = -h * direction[0]
    c[i_v2:i_v2 + n - 1] = -h * direction[1]
    lp['bounds'][lp['i_r']] = (0.0, 0.0)
    res = _solve(lp, c, lp['beq'])
    if res.status == 2:
        return -math.inf
    if res.status != 0:
        raise RuntimeError(f'linprog failed: {res.message}')
    return -res.fun + 0.5 * h * (direction[0] * w1 + direction[1] * w2)


def stop_feasible(j1, i2, m, a1, a2, horizon, n, start_velocity):
    """Return whether some grid control brings the start velocity to rest in T."""
    lp = _program(j1, i2, m, a1, a2, horizon, n, start_velocity)
    lp['bounds'][lp['i_r']] = (0.0, 0.0)
    res = _solve(lp, np.zeros(lp['nvar']), lp['beq'])
    if res.status not in (0, 2):
        raise RuntimeError(f'linprog failed: {res.message}')
    return res.status == 0


def lp_minimum_time(j1, i2, m, a1, a2, d1, d2, n=400, rtol=1e-7, t_low=None,
                    start_velocity=(0.0, 0.0)):
    """Least dimensionless T with r(T) >= 1 on an n-grid (bisection on T)."""
    w1, w2 = start_velocity
    moving = w1 != 0.0 or w2 != 0.0
    if d1 == 0.0 and d2 == 0.0 and not moving:
        return 0.0
    # the minimum time without velocity limits (section 3, from rest) is a
    # lower bound; from a moving start, a small positive time is
    if moving:
        lo = 1e-6 * (abs(w1) + abs(w2) + 1.0)
    else:
        psi = j1 * d1 + i2 * d2
        lo = 2.0 * np.sqrt(max(abs(psi) / m, i2 * abs(d2)))
    if t_low is not None:
        lo = max(lo, t_low)
    lo *= 0.999

    def ratio(horizon):
        return reach_ratio(j1, i2, m, a1, a2, d1, d2, horizon, n, start_velocity=(w1, w2))
    r_lo = ratio(lo)
    if r_lo >= 1.0:
        raise RuntimeError('lower bracket already reachable')
    hi = max(2.0 * lo, 1e-3)
    r_hi = ratio(hi)
    while r_hi < 1.0:
        lo, r_lo = hi, r_hi
        hi *= 2.0
        r_hi = ratio(hi)
    while hi - lo > rtol * hi:
        if math.isfinite(r_lo):
            # secant guess, kept inside the middle of the bracket
            guess = lo + (1.0 - r_lo) * (hi - lo) / (r_hi - r_lo)
        else:
            guess = 0.5 * (lo + hi)
        width = hi - lo
        guess = min(max(guess, lo + 0.01 * width), hi - 0.01 * width)
        r = ratio(guess)
        if r >= 1.0:
            hi, r_hi = guess, r
        else:
            lo, r_lo = guess, r
        if math.isfinite(r_lo) and r_hi - r_lo < 1e-14:
            break
    return hi
