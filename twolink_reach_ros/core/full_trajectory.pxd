# C types for Cython's compilation of full_trajectory.py (pure Python mode), see kernel.py.
#
# full_trajectory.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _full_trajectory. Every declaration
# is a C double, int or array where the Python code holds a float, an int or a
# list of a fixed length, and C division checks remain on (cdivision off): the
# same arithmetic. test_kernel.py checks these declarations against full_trajectory.py.

import cython
from twolink_reach_ros.core cimport _full_model as full_model

cdef bint _COMPILED


cdef class Trajectory:
    cdef public double J, I2, M, k, T
    cdef public int n, count
    cdef public list codes1, codes2, starts, m1, m2, step_arc, step_t, step_h, coefficients
    cdef double law[16]
    cdef double out[8]
    cdef double f[28]

    @cython.locals(lo=cython.int, hi=cython.int, mid=cython.int)
    cpdef int locate(self, double t)

    @cython.locals(h=cython.double, x=cython.double, base=cython.int, c=list,
                   out=cython.p_double, j=cython.int, r=cython.int, i=cython.int)
    cpdef void evaluate(self, double t, int k)

    @cython.locals(k=cython.int, j=cython.int)
    cpdef tuple at(self, double t)

    @cython.locals(result=list, k=cython.int, j=cython.int, t=cython.double)
    cpdef list sample(self, times)

    @cython.locals(out=list, j=cython.int, best=cython.double, best_t=cython.double,
                   k=cython.int, m=cython.int, t=cython.double, v=cython.double,
                   span=cython.double, a=cython.double, b=cython.double, g=cython.double,
                   x1=cython.double, x2=cython.double, f1=cython.double, f2=cython.double,
                   it=cython.int)
    cpdef tuple peaks(self)

    cdef double _speed(self, double t, int j)
