# C types for Cython's compilation of domain.py (pure Python mode), see kernel.py.
#
# domain.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _domain (the vectorised
# functions stay numpy's, compiled as they are). test_kernel.py checks these
# declarations against domain.py.
#
# python: BatchVerdict, batch_verdict, phi0_endpoints, paper_points, boundary (numpy's
# over relay.relay_table, and the pictures' geometry)

import cython

cdef double _SLACK
cdef tuple _FIRST, _SECOND


cdef class Verdict:
    cdef public object reachable, peak_velocity, violated, plan


@cython.locals(w1=cython.double, w2=cython.double, within1=cython.bint, within2=cython.bint,
               answer=Verdict)
cpdef Verdict verdict(parameters, start, target, gamma=*)
