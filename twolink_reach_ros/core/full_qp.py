"""
The quadratic programs of the full model's SQP (no ROS): Goldfarb and Idnani's dual method.

Compiled by Cython with the C types of full_qp.pxd, as one group with the
other modules of the full model (kernel.py); as Python it computes the same
numbers.
"""

from __future__ import annotations


from twolink_reach_ros.core import full_linalg, kernel

#: Whether this module runs compiled (kernel.py): its fixed arrays are then C
#: arrays, which need no list to start from.
_COMPILED = not __file__.endswith('.py')
_INF = float('inf')


class QP:
    """
    A small dense convex QP, solved by Goldfarb and Idnani's dual active-set method.

    minimise 1/2 d^T G d + g^T d subject to N_i^T d = b_i (the first ``meq``
    rows) and N_i^T d >= b_i (the others), G positive definite. Rows of N in
    ``rows`` (row stride 160), right sides in ``rhs``; the solution in
    ``d``, the multipliers (>= 0 for inequalities) in ``u``, ``active`` the
    rows in the active set. :meth:`solve` returns 0 (solved), 1 (infeasible)
    or 2 (degenerate: a constraint dependent on the active ones).
    """

    def __init__(self) -> None:
        self.n = 0
        self.m = 0
        self.meq = 0
        self.nact = 0
        self.hnp = 0.0
        self.its = 0
        self.hn_rows = 0                        # the active rows whose hn and hn2 are current
        if not _COMPILED:                       # (C arrays need no lists)
            self.G = [0.0] * 25600
            self.L = [0.0] * 25600
            self.g = [0.0] * 160
            self.rows = [0.0] * 81920
            self.rhs = [0.0] * 512
            self.d = [0.0] * 160
            self.u = [0.0] * 512
            self.active = [0] * 160
            self.is_active = [0] * 512
            self.hn = [0.0] * 25600              # H N_j of the active rows (H = G^-1)
            self.nhn = [0.0] * 25600             # N^T H N, factored
            self.z = [0.0] * 160
            self.r = [0.0] * 160
            self.w = [0.0] * 160
            self.v = [0.0] * 160
            self.kkt = [0.0] * 102400
            self.kkt_rhs = [0.0] * 320
            self.hn2 = [0.0] * 25600             # N^T H N (its lower triangle)

    def solve(self) -> int:
        n = self.n
        chol = self.L
        hess = self.G
        for j in range(n * 160):
            chol[j] = hess[j]
        if not full_linalg._cholesky(chol, n, 160):
            return 2
        d = self.d
        for j in range(n):
            d[j] = -self.g[j]
        full_linalg._cholesky_solve(chol, n, 160, d, 0)              # the unconstrained minimum
        self.nact = 0
        self.hn_rows = 0
        for j in range(self.m):
            self.is_active[j] = 0
            self.u[j] = 0.0
        added = 0
        for it in range(4 * (self.m + n) + 10):
            self.its += 1
            # the next constraint: an equality not yet active, else the most violated
            p = -1
            worst = 0.0
            for j in range(self.m):
                if self.is_active[j]:
                    continue
                s = self._slack(j)
                scale = 1e-12 * (1.0 + abs(self.rhs[j]) + self._row_norm(j))
                if j < self.meq:
                    p = j
                    break
                if s < -scale and s < worst:
                    worst = s
                    p = j
            if p < 0:
                self._polish()
                return 0
            sign = 1.0
            if p < self.meq and self._slack(p) > 0.0:
                sign = -1.0                          # (an equality approached from above)
            up = 0.0
            while True:
                self._directions(p, sign)
                z = self.z
                r = self.r
                # the partial step: the first active inequality whose multiplier reaches 0
                t1 = _INF
                k = -1
                for a in range(self.nact):
                    j = self.active[a]
                    if j >= self.meq and r[a] > 1e-14:
                        t = self.u[j] / r[a]
                        if t < t1:
                            t1 = t
                            k = a
                zn = 0.0
                for j in range(n):
                    zn += z[j] * self.rows[160 * p + j] * sign
                if zn > 1e-10 * self.hnp:             # (else n_p depends on the active rows)
                    t2 = -sign * self._slack(p) / zn
                else:
                    t2 = _INF
                if t1 == _INF and t2 == _INF:
                    if abs(self._slack(p)) <= 1e-9 * (1.0 + abs(self.rhs[p]) + self._row_norm(p)):
                        self.is_active[p] = 2        # dependent but satisfied: skip it
                        break
                    return 1
                t = t1 if t1 < t2 else t2
                if t2 < _INF:
                    for j in range(n):
                        d[j] += t * z[j]
                for a in range(self.nact):
                    self.u[self.active[a]] -= t * r[a]
                up += t
                if t2 <= t1:
                    self.u[p] = sign * up
                    self.active[self.nact] = p
                    self.is_active[p] = 1
                    self.nact += 1
                    added += 1
                    break
                self._drop(k)
        return 2

    def _polish(self) -> None:
        """
        Solve the KKT system of the final active set again, directly (pivoted elimination).

        The dual method starts from the unconstrained minimum, which is far away
        when G is ill-conditioned (a BFGS matrix with little curvature along the
        constraints); the subtractions then leave the active constraints
        satisfied only to that distance times the rounding. The KKT system
        [[G, -N^T], [N, 0]] (d, u) = (-g, b) of the active rows has no such
        cancellation. Kept only if it solves.
        """
        n = self.n
        q = self.nact
        size = n + q
        if size > 320:
            return
        kkt = self.kkt
        rhs = self.kkt_rhs
        for r in range(size):
            for c in range(size):
                kkt[320 * r + c] = 0.0
        for r in range(n):
            for c in range(n):
                kkt[320 * r + c] = self.G[160 * r + c]
            rhs[r] = -self.g[r]
        for a in range(q):
            j = self.active[a]
            for c in range(n):
                kkt[320 * c + n + a] = -self.rows[160 * j + c]
                kkt[320 * (n + a) + c] = self.rows[160 * j + c]
            rhs[n + a] = self.rhs[j]
        if not full_linalg._gauss(kkt, rhs, size, 320):
            return
        for r in range(n):                      # (keep the dual method's d if it breaks a row)
            self.v[r] = self.d[r]
            self.d[r] = rhs[r]
        for j in range(self.m):
            if self.is_active[j] != 1 and j >= self.meq:
                if self._slack(j) < -1e-10 * (1.0 + abs(self.rhs[j]) + self._row_norm(j)):
                    for r in range(n):
                        self.d[r] = self.v[r]
                    return
        for a in range(q):
            self.u[self.active[a]] = rhs[n + a]

    def _slack(self, j: int) -> float:
        s = -self.rhs[j]
        for i in range(self.n):
            s += self.rows[160 * j + i] * self.d[i]
        return s

    def _row_norm(self, j: int) -> float:
        s = 0.0
        for i in range(self.n):
            s += abs(self.rows[160 * j + i])
        return s

    def _drop(self, k: int) -> None:
        j = self.active[k]
        self.is_active[j] = 0
        self.u[j] = 0.0
        known = self.hn_rows
        hn = self.hn
        hn2 = self.hn2
        for a in range(k, self.nact - 1):
            self.active[a] = self.active[a + 1]
            if a + 1 < known:                   # its H N_j and N^T H N row move up, without k
                for i in range(self.n):
                    hn[160 * a + i] = hn[160 * (a + 1) + i]
                for b in range(a + 1):
                    hn2[160 * a + b] = hn2[160 * (a + 1) + (b + 1 if b >= k else b)]
        if k < known:
            self.hn_rows = known - 1
        self.nact -= 1

    def _directions(self, p: int, sign: float) -> None:
        """Set z = H+ n_p (primal) and r = N* n_p (dual) for the active set, n_p = sign N_p."""
        n = self.n
        q = self.nact
        chol = self.L
        hn = self.hn
        hn2 = self.hn2
        w = self.w
        # H N_j of each active row and N^T H N (its lower triangle: what the Cholesky
        # factorisation reads), kept from the last call: the active set changes by
        # one row at a time (_drop moves the rest), so only the rows added since
        for a in range(self.hn_rows, q):
            j = self.active[a]
            for i in range(n):
                hn[160 * a + i] = self.rows[160 * j + i]
            full_linalg._cholesky_solve(chol, n, 160, hn, 160 * a)
            for b in range(a + 1):
                acc = 0.0
                jb = self.active[b]
                for i in range(n):
                    acc += hn[160 * a + i] * self.rows[160 * jb + i]
                hn2[160 * a + b] = acc
        self.hn_rows = q
        for i in range(n):
            w[i] = sign * self.rows[160 * p + i]
        z = self.z
        for i in range(n):
            z[i] = w[i]
        full_linalg._cholesky_solve(chol, n, 160, z, 0)             # H n_p
        acc = 0.0
        for i in range(n):
            acc += w[i] * z[i]
        self.hnp = acc                              # n_p^T H n_p
        r = self.r
        nhn = self.nhn
        for a in range(q):
            for b in range(a + 1):
                nhn[160 * a + b] = hn2[160 * a + b]
            acc = 0.0
            for i in range(n):
                acc += hn[160 * a + i] * w[i]
            r[a] = acc                              # N^T H n_p
        if q > 0:
            if not full_linalg._cholesky(nhn, q, 160):
                acc = 0.0                           # (dependent rows: the least change)
                for a in range(q):
                    acc += abs(hn2[161 * a])
                for a in range(q):
                    for b in range(a + 1):
                        nhn[160 * a + b] = hn2[160 * a + b]
                for a in range(q):
                    nhn[161 * a] += 1e-12 * (acc / q) + 1e-300
                if not full_linalg._cholesky(nhn, q, 160):
                    for a in range(q):
                        r[a] = 0.0
                    q = 0
            full_linalg._cholesky_solve(nhn, q, 160, r, 0)       # r = (N^T H N)^-1 N^T H n_p
        for a in range(q):
            for i in range(n):
                z[i] -= hn[160 * a + i] * r[a]


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('QP',))
