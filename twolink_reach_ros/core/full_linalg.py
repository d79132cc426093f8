"""
The full model's small dense linear solves (no ROS): Cholesky, Gauss (C arrays, in place).

The QP (:mod:`full_qp`), the SQP (:mod:`full_sqp`), the costate of the
maximum principle (:mod:`full_structure`) and the relay's Newton method
(:mod:`full_relay`) solve with them.

Compiled by Cython with the C types of full_linalg.pxd, as one group with the
other modules of the full model (kernel.py); as Python it computes the same
numbers.
"""

from __future__ import annotations

import math

from twolink_reach_ros.core import kernel


def _cholesky(a: list[float], n: int, lda: int) -> bool:
    """Factor the SPD matrix a (n x n, row stride lda) in place: lower triangle L, a = L L^T."""
    for j in range(n):
        d = a[j * lda + j]
        for k in range(j):
            d -= a[j * lda + k] * a[j * lda + k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        a[j * lda + j] = d
        for i in range(j + 1, n):
            e = a[i * lda + j]
            for k in range(j):
                e -= a[i * lda + k] * a[j * lda + k]
            a[i * lda + j] = e / d
    return True


def _cholesky_solve(a: list[float], n: int, lda: int, b: list[float], off: int) -> None:
    """Solve L L^T x = b[off:off + n] in place (a from :func:`_cholesky`)."""
    for i in range(n):
        e = b[off + i]
        for k in range(i):
            e -= a[i * lda + k] * b[off + k]
        b[off + i] = e / a[i * lda + i]
    for i in range(n - 1, -1, -1):
        e = b[off + i]
        for k in range(i + 1, n):
            e -= a[k * lda + i] * b[off + k]
        b[off + i] = e / a[i * lda + i]


def _gauss(m: list[float], b: list[float], n: int, lda: int) -> bool:
    """Solve m x = b (n x n, row stride lda) in place by Gaussian elimination with pivoting."""
    for col in range(n):
        piv = col
        big = abs(m[lda * col + col])
        for r in range(col + 1, n):
            if abs(m[lda * r + col]) > big:
                big = abs(m[lda * r + col])
                piv = r
        if not big > 1e-300:
            return False
        if piv != col:
            for c in range(col, n):
                t = m[lda * col + c]
                m[lda * col + c] = m[lda * piv + c]
                m[lda * piv + c] = t
            t = b[col]
            b[col] = b[piv]
            b[piv] = t
        for r in range(col + 1, n):
            f = m[lda * r + col] / m[lda * col + col]
            if f != 0.0:
                for c in range(col, n):
                    m[lda * r + c] -= f * m[lda * col + c]
                b[r] -= f * b[col]
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for c in range(r + 1, n):
            acc -= m[lda * r + c] * b[c]
        b[r] = acc / m[lda * r + r]
    return True


def _solve4(m: list[float], b: list[float]) -> bool:
    """Solve the 4 x 4 system m x = b (row-major m) in place by Gaussian elimination."""
    for col in range(4):
        piv = col
        big = abs(m[4 * col + col])
        for r in range(col + 1, 4):
            if abs(m[4 * r + col]) > big:
                big = abs(m[4 * r + col])
                piv = r
        if not big > 1e-300:
            return False
        if piv != col:
            for c in range(4):
                t = m[4 * col + c]
                m[4 * col + c] = m[4 * piv + c]
                m[4 * piv + c] = t
            t = b[col]
            b[col] = b[piv]
            b[piv] = t
        for r in range(col + 1, 4):
            f = m[4 * r + col] / m[4 * col + col]
            for c in range(col, 4):
                m[4 * r + c] -= f * m[4 * col + c]
            b[r] -= f * b[col]
    for r in range(3, -1, -1):
        acc = b[r]
        for c in range(r + 1, 4):
            acc -= m[4 * r + c] * b[c]
        b[r] = acc / m[4 * r + r]
    return True


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ())
