# C types for Cython's compilation of full_linalg.py (pure Python mode), see kernel.py.
#
# full_linalg.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _full_linalg. Every declaration
# is a C double, int or array where the Python code holds a float, an int or a
# list of a fixed length, and C division checks remain on (cdivision off): the
# same arithmetic. test_kernel.py checks these declarations against full_linalg.py.

import cython
from libc cimport math          # math.sin and the others: C's, the same as Python's

@cython.locals(j=cython.int, d=cython.double, k=cython.int, i=cython.int, e=cython.double)
cdef bint _cholesky(double* a, int n, int lda)

@cython.locals(i=cython.int, e=cython.double, k=cython.int)
cdef void _cholesky_solve(double* a, int n, int lda, double* b, int off)

@cython.locals(col=cython.int, piv=cython.int, big=cython.double, r=cython.int, c=cython.int,
               t=cython.double, f=cython.double, acc=cython.double)
cdef bint _solve4(double* m, double* b)

@cython.locals(col=cython.int, piv=cython.int, big=cython.double, r=cython.int, c=cython.int,
               t=cython.double, f=cython.double, acc=cython.double)
cdef bint _gauss(double* m, double* b, int n, int lda)
