"""
Direct transcription of the velocity-limited problem as a linear program.

A test helper, independent of the package's planner: it works in the
original link coordinates of (2.7) (not in psi), with the torques as the
unknowns. The horizon [0, T] is cut into ``n`` equal intervals of length
h = T / n with constant dimensionless torques (M1_k, M2_k) on each, so the
velocities are piecewise linear with nodes v_k and the limits (2.10),
(2.11) hold at every instant exactly when they hold at the nodes. For a
fixed T the program

    maximise r  subject to  (2.7), v_0 = w (the start velocity),
    |M1| <= M, |M2| <= 1, |phi1'_k| <= a1, |phi2'_k| <= a2, v_n = 0,
    phi(T) = p + r * (phi^T - p)

is solved with HiGHS (highspy). ``p`` is the displacement of braking along
the straight line from w to rest in the whole time T (constant torques, on
every grid; ``p = w T / 2``), feasible for every T at least the stopping
time; from rest p = 0 and the program is the classic ``phi(T) = r phi^T``.
The reachable set is convex and contains p, so r(T) >= 1 exactly when the
target is reachable in time T on this grid; the least such T is found by
bisection (with a secant guess inside the bracket). Grid controls are
admissible, so the result is an upper bound of the true minimum time that
converges as n grows.

The unknowns are the impulses u_k = h M_k rather than the torques, and the
displacement rows are divided by h: then the matrix depends on J, I2 and n
alone, and T, M, the limits, the start and the target only move bounds, the
right-hand side, the cost and the coefficient of r. So one HiGHS model per
(J, I2, n) is kept and solved again from the previous optimal basis (dual
simplex, warm): the same optima as a fresh program, three to four times faster.

Variants: ``a1 = a2 = None`` drops the velocity limits (the problem of
section 3); :func:`stop_feasible` drops the final position (the stop);
:func:`support` maximises a direction of the displacement instead.
"""

import functools
import math

import highspy
import numpy as np

INF = highspy.kHighsInf


class GridProgram:
    """The n-interval program for one (J, I2); every other number is set per solve."""

    def __init__(self, j1, i2, n):
        self.n = n
        # variables: u1[0:n], u2[0:n] (impulses h M), v1[1:n], v2[1:n] (interior nodes), r
        self.i_v = (2 * n, 3 * n - 1)
        self.i_r = 4 * n - 2
        nvar = self.i_r + 1
        rows, cols, vals = [], [], []

        def put(row, col, val):
            rows.append(row)
            cols.append(col)
            vals.append(val)
        # v1_{k+1} - v1_k - (u1_k - u2_k) / J = 0,  v2_{k+1} - v2_k - u2_k / I2 = 0   (2.7)
        # with v_0 = w on the right-hand side of row 0 and v_n = 0
        self.start_rows = (0, n)
        row = 0
        for iv, terms in ((self.i_v[0], ((0, -1.0 / j1), (n, 1.0 / j1))),
                          (self.i_v[1], ((n, -1.0 / i2),))):
            for k in range(n):
                if k + 1 < n:
                    put(row, iv + k, 1.0)
                if k >= 1:
                    put(row, iv + k - 1, -1.0)
                for col, val in terms:
                    put(row, col + k, val)
                row += 1
        # phi(T) / h = w / 2 + sum of the interior v (trapezoids), less r (d - p) / h
        self.displacement_rows = (row, row + 1)
        for iv in self.i_v:
            for k in range(n - 1):
                put(row, iv + k, 1.0)
            put(row, self.i_r, 1.0)                 # the coefficient is set per solve
            row += 1
        # column-wise (CSC) for HiGHS: entries sorted by column, then row
        order = np.lexsort((rows, cols))
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = nvar, row
        lp.col_cost_ = np.zeros(nvar)
        lp.col_lower_ = np.full(nvar, -INF)
        lp.col_upper_ = np.full(nvar, INF)
        lp.row_lower_ = np.zeros(row)
        lp.row_upper_ = np.zeros(row)
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = np.concatenate(([0], np.cumsum(np.bincount(cols, minlength=nvar))))
        lp.a_matrix_.index_ = np.asarray(rows)[order]
        lp.a_matrix_.value_ = np.asarray(vals)[order]
        self.highs = highspy.Highs()
        self.highs.setOptionValue('output_flag', False)
        # presolve finds nothing to remove in these banded programs and would lose the basis
        self.highs.setOptionValue('presolve', 'off')
        self.highs.passModel(lp)
        self.columns = np.arange(nvar, dtype=np.int32)

    def solve(self, m, a1, a2, horizon, w, cost, displacement=None, r_bounds=(0.0, 0.0)):
        """
        Solve for one horizon T; return (x, optimum) or None when infeasible.

        ``displacement`` is ((coefficient of r, right-hand side) per joint) or
        None to leave the final position free; ``r_bounds`` bound r.
        """
        n, h, highs = self.n, horizon / self.n, self.highs
        impulse = np.concatenate((np.full(n, h * m), np.full(n, h)))
        velocity = np.concatenate((np.full(n - 1, INF if a1 is None else a1),
                                   np.full(n - 1, INF if a2 is None else a2)))
        highs.changeColsBounds(2 * n, self.columns[:2 * n], -impulse, impulse)
        highs.changeColsBounds(2 * n - 2, self.columns[2 * n:self.i_r], -velocity, velocity)
        highs.changeColBounds(self.i_r, *r_bounds)
        highs.changeColsCost(len(cost), self.columns, cost)
        for row, value in zip(self.start_rows, w):
            highs.changeRowBounds(row, value, value)
        for j, row in enumerate(self.displacement_rows):
            coefficient, rhs = (0.0, None) if displacement is None else displacement[j]
            highs.changeRowBounds(row, -INF if rhs is None else rhs, INF if rhs is None else rhs)
            highs.changeCoeff(row, self.i_r, coefficient)
        highs.run()
        status = highs.getModelStatus()
        if status == highspy.HighsModelStatus.kInfeasible:
            return None
        if status != highspy.HighsModelStatus.kOptimal:
            raise RuntimeError(f'HiGHS failed: {highs.modelStatusToString(status)}')
        return (np.asarray(highs.getSolution().col_value),
                highs.getInfo().objective_function_value)


@functools.cache
def _program(j1, i2, n):
    return GridProgram(j1, i2, n)


def reach_ratio(j1, i2, m, a1, a2, d1, d2, horizon, n, start_velocity=(0.0, 0.0)):
    """
    Return the largest r with p + r (d - p) reachable at rest in time T on an n-grid.

    ``start_velocity`` (dimensionless link velocities) is w; p = w T / 2.
    Returns -inf when no grid control stops in time T.
    """
    program = _program(j1, i2, n)
    w1, w2 = float(start_velocity[0]), float(start_velocity[1])
    h = horizon / n
    p1, p2 = 0.5 * w1 * horizon, 0.5 * w2 * horizon
    cost = np.zeros(program.i_r + 1)
    cost[program.i_r] = -1.0
    # sum of the interior v - r (d - p) / h = p / h - w / 2 = w (n - 1) / 2
    displacement = ((-(d1 - p1) / h, 0.5 * w1 * (n - 1)), (-(d2 - p2) / h, 0.5 * w2 * (n - 1)))
    solution = program.solve(m, a1, a2, horizon, (w1, w2), cost, displacement, (-INF, INF))
    return -math.inf if solution is None else solution[0][program.i_r]


def support(j1, i2, m, a1, a2, direction, horizon, n, start_velocity=(0.0, 0.0)):
    """Return the max of direction . phi(T) over grid controls ending at rest (or -inf)."""
    program = _program(j1, i2, n)
    w1, w2 = float(start_velocity[0]), float(start_velocity[1])
    h = horizon / n
    i_v1, i_v2 = program.i_v
    cost = np.zeros(program.i_r + 1)
    cost[i_v1:i_v1 + n - 1] = -h * direction[0]
    cost[i_v2:i_v2 + n - 1] = -h * direction[1]
    solution = program.solve(m, a1, a2, horizon, (w1, w2), cost)
    if solution is None:
        return -math.inf
    return -solution[1] + 0.5 * h * (direction[0] * w1 + direction[1] * w2)


def stop_feasible(j1, i2, m, a1, a2, horizon, n, start_velocity):
    """Return whether some grid control brings the start velocity to rest in T."""
    program = _program(j1, i2, n)
    w = (float(start_velocity[0]), float(start_velocity[1]))
    return program.solve(m, a1, a2, horizon, w, np.zeros(program.i_r + 1)) is not None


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
