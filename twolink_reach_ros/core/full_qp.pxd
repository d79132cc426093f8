# C types for Cython's compilation of full_qp.py (pure Python mode), see kernel.py.
#
# full_qp.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _full_qp. Every declaration
# is a C double, int or array where the Python code holds a float, an int or a
# list of a fixed length, and C division checks remain on (cdivision off): the
# same arithmetic. test_kernel.py checks these declarations against full_qp.py.

import cython
from twolink_reach_ros.core cimport _full_linalg as full_linalg

cdef bint _COMPILED
cdef double _INF


cdef class QP:
    cdef public int n, m, meq, nact, its
    cdef int hn_rows
    cdef double hnp
    cdef public double G[25600]
    cdef double L[25600]
    cdef public double g[160]
    cdef public double rows[81920]
    cdef public double rhs[512]
    cdef public double d[160]
    cdef public double u[512]
    cdef public int active[160]
    cdef int is_active[512]
    cdef double hn[25600]
    cdef double nhn[25600]
    cdef double z[160]
    cdef double r[160]
    cdef double w[160]
    cdef double v[160]
    cdef double kkt[102400]
    cdef double kkt_rhs[320]
    cdef double hn2[25600]

    @cython.locals(n=cython.int, q=cython.int, size=cython.int, kkt=cython.p_double,
                   rhs=cython.p_double, r=cython.int, c=cython.int, a=cython.int, j=cython.int)
    cdef void _polish(self)

    @cython.locals(n=cython.int, chol=cython.p_double, hess=cython.p_double, j=cython.int,
                   d=cython.p_double, added=cython.int, it=cython.int, p=cython.int,
                   worst=cython.double, s=cython.double, scale=cython.double,
                   sign=cython.double, up=cython.double, z=cython.p_double, r=cython.p_double,
                   t1=cython.double, k=cython.int, a=cython.int, t=cython.double,
                   zn=cython.double, t2=cython.double)
    cpdef int solve(self)

    @cython.locals(s=cython.double, i=cython.int)
    cdef double _slack(self, int j)

    @cython.locals(s=cython.double, i=cython.int)
    cdef double _row_norm(self, int j)

    @cython.locals(j=cython.int, a=cython.int, known=cython.int, hn=cython.p_double,
                   hn2=cython.p_double, i=cython.int, b=cython.int)
    cdef void _drop(self, int k)

    @cython.locals(n=cython.int, q=cython.int, chol=cython.p_double, hn=cython.p_double,
                   hn2=cython.p_double, w=cython.p_double, a=cython.int, j=cython.int, i=cython.int,
                   z=cython.p_double, r=cython.p_double, nhn=cython.p_double, b=cython.int,
                   acc=cython.double, jb=cython.int)
    cdef void _directions(self, int p, double sign)
