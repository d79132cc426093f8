"""
Direct transcription of the velocity-limited problem as a linear program.

A test helper, independent of the package's planner: it works in the
original link coordinates of (2.7) (not in psi), with the torques as the
unknowns. The horizon [0, T] is cut into ``n`` equal intervals with
constant dimensionless torques (M1_k, M2_k) on each, so the velocities are
piecewise linear with nodes v_k and the limits (2.10), (2.11) hold at every
instant exactly when they hold at the nodes. For a fixed T the program

    maximise r  subject to  (2.7), (2.8), |M1| <= M, |M2| <= 1,
    |phi1'_k| <= a1, |phi2'_k| <= a2, v_n = 0, phi(T) = r * phi^T

is solved with scipy.optimize.linprog (HiGHS). The reachable set is convex
and contains the origin, so r(T) >= 1 exactly when the target is reachable
in time T on this grid; the least such T is found by bisection (with a
secant guess inside the bracket). Grid controls are admissible, so the
result is an upper bound of the true minimum time that converges as n grows.
"""

import numpy as np
from scipy.optimize import linprog
from scipy.sparse import coo_matrix


def reach_ratio(j1, i2, m, a1, a2, d1, d2, horizon, n, full=False):
    """
    Largest r with r * (d1, d2) reachable at rest in time T on an n-grid.

    With ``full``, return (r, M1, M2, v1, v2): the torques per interval and
    the velocities at all n + 1 nodes.
    """
    h = horizon / n
    # variables: M1[0:n], M2[0:n], v1[1:n], v2[1:n] (interior nodes), r
    i_m1, i_m2 = 0, n
    i_v1, i_v2 = 2 * n, 3 * n - 1
    i_r = 4 * n - 2
    nvar = i_r + 1
    rows, cols, vals = [], [], []
    beq = []
    row = 0
    for k in range(n):
        # v1_{k+1} - v1_k - h (M1_k - M2_k) / J = 0   (2.7)
        for (iv, terms) in ((i_v1, ((i_m1, -h / j1), (i_m2, h / j1))),
                            (i_v2, ((i_m2, -h / i2),))):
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
            beq.append(0.0)
            row += 1
    # displacements: sum_k h (v_k + v_{k+1}) / 2 = h * sum interior v = r d
    for iv, d in ((i_v1, d1), (i_v2, d2)):
        for k in range(n - 1):
            rows.append(row)
            cols.append(iv + k)
            vals.append(h)
        rows.append(row)
        cols.append(i_r)
        vals.append(-d)
        beq.append(0.0)
        row += 1
    a_eq = coo_matrix((vals, (rows, cols)), shape=(row, nvar)).tocsr()
    bounds = ([(-m, m)] * n + [(-1.0, 1.0)] * n + [(-a1, a1)] * (n - 1)
              + [(-a2, a2)] * (n - 1) + [(0.0, None)])
    c = np.zeros(nvar)
    c[i_r] = -1.0
    res = linprog(c, A_eq=a_eq, b_eq=np.array(beq), bounds=bounds, method='highs')
    if res.status != 0:
        raise RuntimeError(f'linprog failed: {res.message}')
    x = res.x
    if not full:
        return x[i_r]
    zero = np.zeros(1)
    return (x[i_r], x[i_m1:i_m1 + n], x[i_m2:i_m2 + n],
            np.concatenate((zero, x[i_v1:i_v1 + n - 1], zero)),
            np.concatenate((zero, x[i_v2:i_v2 + n - 1], zero)))


def lp_minimum_time(j1, i2, m, a1, a2, d1, d2, n=400, rtol=1e-7, t_low=None):
    """Least dimensionless T with r(T) >= 1 on an n-grid (bisection on T)."""
    if d1 == 0.0 and d2 == 0.0:
        return 0.0
    # the unconstrained minimum time (section 3) is a lower bound
    psi = j1 * d1 + i2 * d2
    lo = 2.0 * np.sqrt(max(abs(psi) / m, i2 * abs(d2)))
    if t_low is not None:
        lo = max(lo, t_low)
    lo *= 0.999
    r_lo = reach_ratio(j1, i2, m, a1, a2, d1, d2, lo, n)
    if r_lo >= 1.0:
        raise RuntimeError('lower bracket already reachable')
    hi = max(2.0 * lo, 1e-3)
    r_hi = reach_ratio(j1, i2, m, a1, a2, d1, d2, hi, n)
    while r_hi < 1.0:
        lo, r_lo = hi, r_hi
        hi *= 2.0
        r_hi = reach_ratio(j1, i2, m, a1, a2, d1, d2, hi, n)
    while hi - lo > rtol * hi:
        # secant guess, kept inside the middle of the bracket
        guess = lo + (1.0 - r_lo) * (hi - lo) / (r_hi - r_lo)
        width = hi - lo
        guess = min(max(guess, lo + 0.01 * width), hi - 0.01 * width)
        r = reach_ratio(j1, i2, m, a1, a2, d1, d2, guess, n)
        if r >= 1.0:
            hi, r_hi = guess, r
        else:
            lo, r_lo = guess, r
        if r_hi - r_lo < 1e-14:
            break
    return hi
