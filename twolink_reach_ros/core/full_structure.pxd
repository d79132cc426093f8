# C types for Cython's compilation of full_structure.py (pure Python mode), see kernel.py.
#
# full_structure.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _full_structure. Every declaration
# is a C double, int or array where the Python code holds a float, an int or a
# list of a fixed length, and C division checks remain on (cdivision off): the
# same arithmetic. test_kernel.py checks these declarations against full_structure.py.

import cython
from twolink_reach_ros.core cimport _full_linalg as full_linalg, _full_model as full_model
from twolink_reach_ros.core cimport _full_sqp as full_sqp
from twolink_reach_ros.core cimport _full_trajectory as full_trajectory

cdef double _INF
cdef int _NY
cdef int _SLOTS


cdef class Planner(full_sqp.SQP):
    @cython.locals(flow=full_model.Flow, n=cython.int, lam=cython.p_double, m_end=cython.int,
                   i=cython.int, c=cython.int, j=cython.int, first=cython.int, last=cython.int,
                   ell=cython.p_double, r=cython.int, acc=cython.double, m=cython.int,
                   k=cython.int, sk=cython.double, a=cython.int, slot=cython.int)
    cpdef double certify(self)

    @cython.locals(flow=full_model.Flow, c1=cython.int, c2=cython.int, b1=cython.double,
                   b2=cython.double, held1=cython.bint, held2=cython.bint, at1=cython.bint,
                   at2=cython.bint, v=cython.int, s1=cython.int, s2=cython.int, acc=tuple,
                   e1=cython.double, e2=cython.double, ks=cython.double, kc=cython.double,
                   sgn=cython.int, cross=cython.bint, den=cython.double, hold=cython.int)
    cdef void _needles(self, int i, double s, double p1, double p2, double w1, double w2,
                       double* lam)

    @cython.locals(slot=cython.int)
    cdef void _record(self, double value, int i, double s, int s1, int s2)

    @cython.locals(signature=tuple, best=cython.int, value=cython.double, slot=cython.int,
                   i=cython.int, s1=cython.int, s2=cython.int)
    cdef bint _pick(self, list banned)

    @cython.locals(banned=list, pending=tuple, last=cython.int, rnd=cython.int,
                   status=cython.int, worst=cython.double, touched=cython.int, c=cython.int,
                   cleaned=cython.bint, signature=tuple, seen=tuple, infeasible=cython.int,
                   j=cython.int)
    cpdef int solve(self, int rounds, double tol_end, double needle)

    @cython.locals(flow=full_model.Flow, j=cython.int, n=cython.int, err=cython.double,
                   e=cython.double,
                   viol=cython.double, c=cython.int, arcs=list, start=cython.double,
                   i=cython.int, m1=cython.double, m2=cython.double, steps=list,
                   idx=cython.int, row=list, r=cython.int, T=cython.double, m=cython.int,
                   t=cython.double, q=cython.int, v=cython.double, held=cython.bint)
    cpdef full_trajectory.Trajectory trajectory(self, double tol)

    cpdef bint pick(self, list banned)

    cpdef void insert(self, int i, double s, int c1, int c2)

    cpdef bint violated(self)

    cpdef void touch_at(self, int c)

    cpdef tuple signature(self)

    cpdef bint cleanup_public(self)

    cpdef bint touch_public(self)

    @cython.locals(i=cython.int)
    cdef tuple _signature(self)

    @cython.locals(changed=cython.bint, m=cython.int, i=cython.int)
    cdef bint _cleanup(self)

    @cython.locals(best=cython.int, big=cython.double, c=cython.int, signature=tuple)
    cdef int _touch(self, list banned)

    @cython.locals(best=cython.int, big=cython.double, c=cython.int)
    cdef bint _violated(self)

    @cython.locals(i=cython.int, q=cython.int, s=cython.double, flow=full_model.Flow, x=cython.int,
                   j=cython.int, code=cython.int, joint=cython.int, c1=cython.int,
                   c2=cython.int, p=cython.double, ks=cython.double, kc=cython.double,
                   w1=cython.double, w2=cython.double, sign1=cython.int, m1=cython.double,
                   m2=cython.double, den=cython.double)
    cdef void _touch_at(self, int best)

    @cython.locals(tau=cython.double, lo=cython.double, hi=cython.double, n=cython.int,
                   at=cython.int, length=cython.double)
    cdef void _insert_over(self, int i, int q, double s, int c1, int c2)

    @cython.locals(tol=cython.double, it=cython.int, mid=cython.double)
    cdef double _edge(self, int i, int q, double inside, double outside)

    @cython.locals(n=cython.int, tau=cython.double, eps=cython.double, at=cython.int,
                   split=cython.bint, shift=cython.int, j=cython.int)
    cdef void _insert(self, int i, double s, int c1, int c2)
