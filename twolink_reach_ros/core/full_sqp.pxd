# C types for Cython's compilation of full_sqp.py (pure Python mode), see kernel.py.
#
# full_sqp.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _full_sqp. Every declaration
# is a C double, int or array where the Python code holds a float, an int or a
# list of a fixed length, and C division checks remain on (cdivision off): the
# same arithmetic. test_kernel.py checks these declarations against full_sqp.py.

import cython
from twolink_reach_ros.core cimport _full_constraints as full_constraints
from twolink_reach_ros.core cimport _full_linalg as full_linalg, _full_model as full_model
from twolink_reach_ros.core cimport _full_qp as full_qp

cdef double _INF


cdef class SQP(full_constraints.Constraints):
    @cython.locals(total=cython.double, pen=cython.double, i=cython.int, j=cython.int,
                   c=cython.int)
    cdef double _merit(self, bint paths=*)

    @cython.locals(nt=cython.int, col=cython.int, j=cython.int, u=cython.double, c=cython.int)
    cdef void _lagrangian_gradient(self, double* out)

    @cython.locals(qp=full_qp.QP, nt=cython.int, j=cython.int, col=cython.int, m=cython.int,
                   c=cython.int, i=cython.int, joint=cython.int, bound=cython.double,
                   sign=cython.int, cc=cython.int, ne=cython.int, npc=cython.int,
                   nx=cython.int, r=cython.int)
    cdef void _build_qp(self, bint elastic)

    @cython.locals(nt=cython.int, T=cython.double, i=cython.int, bound=cython.double,
                   seen=tuple, far=cython.double, j=cython.int, e=cython.double)
    cdef bint _near(self)

    @cython.locals(nt=cython.int, j=cython.int, col=cython.int)
    cdef void _reset_hessian(self)

    @cython.locals(flow=full_model.Flow, i=cython.int, j=cython.int)
    cdef void _clamp(self)

    @cython.locals(nt=cython.int, ne=cython.int, r=cython.int, c=cython.int, acc=cython.double,
                   col=cython.int)
    cdef bint _correct(self)


    @cython.locals(nt=cython.int, col=cython.int, j=cython.int, h=cython.double, r=cython.int,
                   big=cython.double, c=cython.int, v=cython.double, shift=cython.double,
                   attempt=cython.int)
    cdef bint _fd_hessian(self)

    @cython.locals(nt=cython.int, final=cython.double, it=cython.int, status=cython.int,
                   qp=full_qp.QP, step=cython.double, col=cython.int, umax=cython.double,
                   j=cython.int, c=cython.int, phi0=cython.double, slope=cython.double,
                   i=cython.int, pen=cython.double, alpha=cython.double,
                   accepted=cython.bint, ls=cython.int, phi=cython.double, sb=cython.double,
                   sy=cython.double, r=cython.int, acc=cython.double, damp=cython.double,
                   sr=cython.double, exact=cython.bint, poor=cython.int, reach=cython.double,
                   gain=cython.double, fresh=cython.bint, bound=cython.double,
                   floor=cython.double,
                   slow=cython.int, last_step=cython.double)
    cpdef int sqp(self, int max_iter, double tol_end)
