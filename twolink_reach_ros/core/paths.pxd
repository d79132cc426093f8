# C types for Cython's compilation of paths.py (pure Python mode), see kernel.py.
#
# paths.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _paths. Nothing here
# changes what the code computes: every declaration is a C double, int or
# array where the Python code holds a float, an int or a list of a fixed
# length, and C division checks remain on (cdivision off), so a division by
# zero raises as in Python. test_kernel.py checks these declarations
# against paths.py.

import cython

cdef bint _COMPILED
cdef double _INF, _SEGMENT, _SWITCH
cdef int CAPACITY


cdef class Path:
    cdef public int n
    cdef double breaks[65]                      # CAPACITY + 1
    cdef double ru[64]                          # CAPACITY
    cdef double rz[64]

    cpdef void append(self, double end, double rate_u, double rate_z)

    @cython.locals(n=cython.int, i=cython.int)
    cpdef tuple lists(self)

    @cython.locals(i=cython.int)
    cpdef void negate(self)


@cython.locals(path=Path, i=cython.int)
cdef Path path_of(list breaks, list rates_u, list rates_z)

@cython.locals(count=cython.int, at=cython.int[4], weights=cython.double[16], k=cython.int,
               i=cython.int, p0=Path, p1=Path, p2=Path, p3=Path, path=Path,
               end=cython.double, ru=cython.double, rz=cython.double, a=cython.double,
               e=cython.double)
cdef void combine(list parts, double horizon, Path out)

@cython.locals(out=Path, beta=cython.double)
cdef Path blend(Path first, Path second, double alpha)

cpdef tuple controls(path, double m, double scale)

@cython.locals(count=cython.int, horizon=cython.double, eps=cython.double, tol=cython.double,
               ends=cython.double[64], changes_u=cython.double[64],
               changes_z=cython.double[64], kept=cython.bint[64], n=cython.int,
               short=cython.bint, i=cython.int, j=cython.int, k=cython.int, best=cython.int,
               low=cython.int, h=cython.double, shortest=cython.double,
               previous=cython.double, least=cython.double, error=cython.double,
               switch_u=cython.double, start=cython.double, end=cython.double,
               m1=cython.double, m2=cython.double, last1=cython.double,
               last2=cython.double, bounds=list, out=list)
cdef tuple path_controls(Path path, double m, double scale)

@cython.locals(u=cython.double, z=cython.double, x=cython.double, y=cython.double,
               a=cython.double, e=cython.double, h=cython.double, i=cython.int)
cpdef tuple end_state(double u0, double z0, list bounds, list rates)
