# C types for Cython's compilation of full_relay.py (pure Python mode), see kernel.py.
#
# full_relay.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _full_relay. Every declaration
# is a C double, int or array where the Python code holds a float, an int or a
# list of a fixed length, and C division checks remain on (cdivision off): the
# same arithmetic. test_kernel.py checks these declarations against full_relay.py.

import cython
from twolink_reach_ros.core cimport _full_linalg as full_linalg, _full_model as full_model

cdef double _INF

@cython.locals(count1=cython.int, count2=cython.int, nz=cython.int, scale=cython.double,
               result=object, end=list, jacobian=list, norm=cython.double,
               m4=cython.double[16],
               b4=cython.double[4], it=cython.int, r=cython.int, c=cython.int,
               biggest=cython.double, alpha=cython.double, reach=cython.double,
               moved=cython.bint, ls=cython.int, trial=list, got=object, e=list,
               trial_norm=cython.double)
cpdef tuple relay_newton(full_model.Flow flow, list signs1, list signs2, z, x0, target,
                         int iterations, double tol_end, double tol_accept)

@cython.locals(events=list, nz=cython.int, T=cython.double, codes1=list, codes2=list,
               taus=list, piece1=cython.int, piece2=cython.int, last=cython.double,
               event=tuple, n=cython.int, end=list, jacobian=list, base=cython.int,
               position=cython.int, joint=cython.int, column=cython.int, r=cython.int)
cdef object _relay_end(full_model.Flow flow, list signs1, list signs2, int count1, int count2,
                       list z, x0, target)
