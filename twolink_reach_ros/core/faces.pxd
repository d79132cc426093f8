# C types for Cython's compilation of faces.py (pure Python mode), see kernel.py.
#
# faces.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _faces. Every declaration
# is a C double, int or array where the Python code holds a float, an int or
# a list of a fixed length, and C division checks remain on (cdivision
# off): the same arithmetic. test_kernel.py checks these declarations
# against faces.py.
#
# python: face_lines, rest_profile, face_value, vertex_displacement (the
# batch's and the tests' geometry, not the planner's loop)

import cython
from twolink_reach_ros.core cimport _paths as paths

cdef bint _COMPILED
cdef double _INF, _NEWTON, _TIME


cdef class Face:
    cdef public int n, count
    cdef public double first, second
    # the lines (slopes, values at t = 0, coefficients of T), at most 7 (face_lines)
    cdef double ss[7]
    cdef double aa[7]
    cdef double tt[7]
    # their lower envelope at the last T (_hull)
    cdef double hs[7]
    cdef double ha[7]
    cdef double ht[7]
    cdef double hx[7]
    cdef double hd[7]

    cdef void _set(self, int f, double m, double b, double c, double u0, double z0)

    @cython.locals(i=cython.int)
    cdef void _put(self, double a, double s, double tau)

    @cython.locals(k=cython.int, i=cython.int, s=cython.double, tau=cython.double,
                   value=cython.double, start=cython.double, rate=cython.double,
                   gap=cython.double)
    cdef void _hull(self, double horizon)

    @cython.locals(total=cython.double)
    cpdef tuple value(self, double horizon)

    @cython.locals(count=cython.int, i=cython.int, total=cython.double, first=cython.double,
                   second=cython.double, low=cython.double, d_low=cython.double,
                   high=cython.double, d_high=cython.double, tau=cython.double)
    cpdef double area(self, double horizon)

    @cython.locals(count=cython.int, i=cython.int, high=cython.double, last=cython.double)
    cpdef void profile(self, double horizon, paths.Path path)

    @cython.locals(value=cython.double, first=cython.double, second=cython.double,
                   tol=cython.double, low=cython.double, t=cython.double, high=cython.double,
                   rest=cython.double, disc=cython.double, guess=cython.double)
    cpdef double bound(self, double target, double t_low, double scale)


@cython.locals(face=Face)
cdef Face make_face(int f, double m, double b, double c, double u0, double z0)
