# C types for Cython's compilation of arcs.py (pure Python mode), see kernel.py.
#
# arcs.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _arcs. Every declaration
# is a C double, int or array where the Python code holds a float, an int or
# a list of a fixed length, and C division checks remain on (cdivision
# off): the same arithmetic. test_kernel.py checks these declarations
# against arcs.py.
#
# python: _resample, _knot_integral, Member.has_top, Arc.leader, Arc.lowest, Arc._fallback
# (the lowest path's rare case, and the tests')

import cython
from twolink_reach_ros.core cimport _paths as paths

cdef bint _COMPILED
cdef double _INF, _ARC_CASE
cdef int LEFT_TURN, LEFT_FLOOR, LEFT_RISE, LEFT_ONTO_CAP, LEFT_DEFICIT
cdef int RIGHT_TURN, RIGHT_FLOOR, RIGHT_REST, RIGHT_FROM_CAP, RIGHT_DEFICIT
cdef int TOP_PEAK, TOP_CAP, TOP_NONE, _CASE_COUNT
cdef tuple _CASE_LEFT, _CASE_RIGHT, _CASE_TOP

cpdef bint cone_is_arc(double m, int cone)

@cython.locals(total=cython.double, i=cython.int)
cdef double _integral(double* ts, double* vs, int n)

@cython.locals(total=cython.double, i=cython.int, t0=cython.double, t1=cython.double,
               a=cython.double, e=cython.double)
cdef double _partial_integral(double* ts, double* vs, int n, double low, double high)

cdef double _between(double t0, double v0, double t1, double v1, double t)


cdef class Trial:
    cdef public double ra, fb, pa, pb, t1, t2


cdef class Member:
    cdef public double lam, T, ra, fb, pa, pb, t1, t2, m1, m2, X, Y
    cdef public int case


cdef class Arc:
    cdef public double m, b, c, r, sg, x0, y0, depth, cap, g0, k
    cdef public bint tracker_is_z, plateau
    cdef public int hint, gn
    cdef double gt[4]
    cdef double gv[4]
    cdef public double rise_end, fall_start
    cdef Trial trial

    @cython.locals(m=cython.double, y0=cython.double, tp=cython.double, b=cython.double,
                   half=cython.double, q1=cython.double, q2=cython.double)
    cdef void _leader(self, double horizon)

    @cython.locals(trial=Trial, r=cython.double, k=cython.double, c=cython.double,
                   g0=cython.double, depth=cython.double, cap=cython.double,
                   x0=cython.double, sg=cython.double, mu=cython.double, q=cython.double,
                   a0=cython.double, a1=cython.double, b0=cython.double, b2=cython.double,
                   t1=cython.double, t2=cython.double, known1=cython.bint,
                   known2=cython.bint, c0=cython.double, c1=cython.double,
                   d0=cython.double, d2=cython.double, pa0=cython.double,
                   pa1=cython.double, pb0=cython.double, pb2=cython.double,
                   mid=cython.double, e11=cython.double, e12=cython.double,
                   e21=cython.double, e22=cython.double, f1=cython.double,
                   f2=cython.double, det=cython.double, tm_rest=cython.double)
    cdef bint _solve_case(self, int left, int right, int top, double lam, double horizon)

    @cython.locals(left=cython.int, right=cython.int, top=cython.int, trial=Trial,
                   ra=cython.double, fb=cython.double, pa=cython.double, pb=cython.double,
                   t1=cython.double, t2=cython.double, r=cython.double,
                   depth=cython.double, cap=cython.double, x0=cython.double,
                   rise_end=cython.double, fall_start=cython.double, eps=cython.double,
                   th=cython.double, th2=cython.double, loose=cython.double,
                   mu=cython.double, on_plateau0=cython.bint, on_plateau1=cython.bint,
                   slack0=cython.double, slack1=cython.double, m1=cython.double,
                   m2=cython.double, member=Member)
    cdef Member _check(self, int case, double lam, double horizon)

    @cython.locals(hint=cython.int, case=cython.int, found=Member)
    cpdef Member member(self, double lam, double horizon)

    @cython.locals(ts=cython.double[8], xs=cython.double[8], n=cython.int, t1=cython.double,
                   t2=cython.double)
    cdef void _finish(self, Member member)

    @cython.locals(r=cython.double, depth=cython.double, x0=cython.double,
                   horizon=cython.double, case=cython.int, left=cython.int,
                   right=cython.int, top=cython.int, ra=cython.double, fb=cython.double,
                   n=cython.int, i=cython.int)
    cdef int _tracker(self, Member member, double* ts, double* xs)

    @cython.locals(ts=cython.double[16], xs=cython.double[16], horizon=cython.double,
                   n=cython.int, i=cython.int, j=cython.int, k=cython.int,
                   knots=cython.double[24], count=cython.int, extra=cython.int,
                   t=cython.double, out=paths.Path, c=cython.double, x_prev=cython.double,
                   y_prev=cython.double, x=cython.double, g=cython.double, y=cython.double,
                   h=cython.double)
    cpdef paths.Path path(self, Member member)


cpdef tuple arc_for(double m, double b, double c, double u0, double z0, int cone)
