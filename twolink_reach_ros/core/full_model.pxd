# C types for Cython's compilation of full_model.py (pure Python mode), see kernel.py.
#
# full_model.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _full_model. Every declaration
# is a C double, int or array where the Python code holds a float, an int or a
# list of a fixed length, and C division checks remain on (cdivision off): the
# same arithmetic. test_kernel.py checks these declarations against full_model.py.

import cython
from libc cimport math          # math.sin and the others: C's, the same as Python's

cdef bint _COMPILED
cdef double _INF
cdef int _NY
cdef double _C[16]
cdef int _A_START[16]
cdef int _A_INDEX[82]
cdef Py_ssize_t _A_ROW[82]
cdef double _A_VALUE[82]
cdef double _E3[12]
cdef double _E5[12]
cdef double _D[64]

@cython.locals(out=cython.double[2])
cpdef tuple accelerations(double inertia_psi, double inertia2, double k, double phi1,
                          double phi2, double w1, double w2, double q1, double q2)

@cython.locals(r1=cython.double, r2=cython.double, a1=cython.double)
cdef void _solve(double inertia_psi, double inertia2, double ks, double kc, double w1,
                 double w2, double q1, double q2, double* out, int at)

@cython.locals(s=cython.double, c=cython.double, ks=cython.double, kc=cython.double,
               held1=cython.bint, held2=cython.bint, j=cython.int, acc1=cython.double,
               acc2=cython.double, g=cython.double, den=cython.double, det=cython.double,
               e1=cython.double, e2=cython.double, g1=cython.double, g2=cython.double)
cdef void _arc_law(double J, double I2, double k, int c1, int c2, double m1, double m2,
                   double p1, double p2, double w1, double w2, bint jac, double* law)


@cython.locals(acc=cython.double)
cdef double _dense_value(double* f, int j, int stride, double x)

@cython.locals(rate=cython.double)
cdef double _initial_step(double w1, double w2, double acc1, double acc2, double tol)


cdef class Flow:
    cdef public double J, I2, M, a1, a2, k, tol
    cdef public int n, ntheta, nsteps, failed, cached
    cdef public bint frozen
    cdef public double frozen_err, wild1, wild2
    cdef double sched[8192]
    cdef int sched_first[65]
    cdef public int code1[64]
    cdef public int code2[64]
    cdef public int free1[64]
    cdef public int free2[64]
    cdef public double theta[96]
    cdef public double xs[260]
    cdef public double jac[24960]
    cdef public double fend[256]
    cdef public double peak[256]
    cdef public int peak_step[256]
    cdef public double peak_at[256]
    cdef public int first_step[65]
    cdef public double step_t[8192]
    cdef public double step_h[8192]
    cdef double step_y[229376]
    cdef double y[28]
    cdef double ynew[28]
    cdef double stage[28]
    cdef double K[448]
    cdef double dense[196]
    cdef public double law[16]
    cdef public double point[28]
    cdef public double x0[4]
    cdef public double phi_end[1024]

    @cython.locals(i=cython.int)
    cpdef void set_arcs(self, int n, codes1, codes2, free1, free2, int ntheta)

    @cython.locals(c1=cython.int, c2=cython.int, m1=cython.double, m2=cython.double)
    cpdef void evaluate(self, int i, double p1, double p2, double w1, double w2, bint jac)

    cdef int _width(self, int i, int ny)


    @cython.locals(aug=cython.bint, law=cython.p_double, out=cython.p_double,
                   o=cython.Py_ssize_t, col=cython.int, b=cython.Py_ssize_t, g10=cython.double,
                   g11=cython.double, g12=cython.double, g13=cython.double, g20=cython.double,
                   g21=cython.double, g22=cython.double, g23=cython.double, v0=cython.double,
                   v1=cython.double, v2=cython.double, v3=cython.double)
    cdef void _rhs(self, int i, double* y, int row, int ny)

    # (j and at as Py_ssize_t: at + 1 ... at + 7 are then the next addresses, not an int
    # sum each that the compiler must wrap and widen)
    @cython.locals(stages=cython.p_double, stage=cython.p_double, s=cython.int, lo=cython.int,
                   hi=cython.int, j=cython.Py_ssize_t, acc0=cython.double,
                   acc1=cython.double, acc2=cython.double, acc3=cython.double,
                   acc4=cython.double, acc5=cython.double, acc6=cython.double,
                   acc7=cython.double, a=cython.int,
                   coef=cython.double, at=cython.Py_ssize_t)
    cdef void _stages(self, int i, double* y, double h, int ny, int last)

    @cython.locals(j=cython.int)
    cpdef bint run(self, x0, theta, double tol, bint with_jac, bint record)

    @cython.locals(n=cython.int, nt=cython.int, ny=cython.int, j=cython.int, i=cython.int,
                   h_next=cython.double, tau=cython.double, y=cython.p_double)
    cpdef bint integrate(self, double tol, bint with_jac, bint record)

    @cython.locals(nt=cython.int, y=cython.p_double, src=cython.int, dst=cython.int,
                   jac=cython.p_double, col=cython.int, r=cython.int, m=cython.int,
                   acc=cython.double, f=cython.int)
    cdef void _propagate(self, int i)

    @cython.locals(y=cython.p_double, ynew=cython.p_double, stages=cython.p_double,
                   tol=cython.double, t=cython.double, steps=cython.int, last=cython.bint,
                   j=cython.int, err=cython.double, idx=cython.int, factor=cython.double,
                   h_new=cython.double, width=cython.int)
    cdef double _integrate_arc(self, int i, double tau, int ny, double h, bint record)

    @cython.locals(y=cython.p_double, stages=cython.p_double, t=cython.double, lo=cython.int,
                   hi=cython.int, k=cython.int, last=cython.bint, j=cython.int, err=cython.double,
                   idx=cython.int, width=cython.int)
    cdef double _integrate_frozen(self, int i, double tau, int ny, double h, bint record)

    @cython.locals(stages=cython.p_double, tol=cython.double, err5=cython.double,
                   err3=cython.double, j=cython.int, e5=cython.double, e3=cython.double,
                   s=cython.int, new=cython.double, scale=cython.double)
    cdef double _error(self, double* y, double h)

    @cython.locals(count=cython.int, i=cython.int, tau=cython.double, k=cython.int)
    cpdef void freeze(self)

    @cython.locals(q=cython.int)
    cdef void _peaks_start(self, int i)

    @cython.locals(c1=cython.int, c2=cython.int, values=cython.p_double, q=cython.int,
                   v=cython.double, slot=cython.int, at_end=cython.bint, cross=cython.bint)
    cdef void _sample(self, int i, double t, double* y, int step)

    @cython.locals(i=cython.int, y=cython.p_double, h=cython.double, stages=cython.p_double,
                   dense=cython.p_double, j=cython.int, acc=cython.double, a=cython.int,
                   delta=cython.double, r=cython.int, s=cython.int, width=cython.int)
    cpdef void dense_step(self, int idx, int ny)

    @cython.locals(lo=cython.int, hi=cython.int, mid=cython.int)
    cdef int _arc_of(self, int idx)

    @cython.locals(out=cython.p_double, x=cython.double, dense=cython.p_double, j=cython.int)
    cpdef void dense_at(self, int idx, double t, int ny)

    @cython.locals(x=cython.double)
    cpdef double dense_component(self, int idx, double t, int j)
