# C types for Cython's compilation of full_constraints.py (pure Python mode), see kernel.py.
#
# full_constraints.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _full_constraints. Every declaration
# is a C double, int or array where the Python code holds a float, an int or a
# list of a fixed length, and C division checks remain on (cdivision off): the
# same arithmetic. test_kernel.py checks these declarations against full_constraints.py.

import cython
from libc cimport math          # math.sin and the others: C's, the same as Python's
from twolink_reach_ros.core cimport _full_model as full_model, _full_qp as full_qp

cdef bint _COMPILED
cdef double _INF
cdef double PEAK_MARGIN
cdef int _NY


cdef class Constraints:
    cdef public full_model.Flow flow
    cdef public full_qp.QP qp
    cdef public double J, I2, M, a1, a2, k
    cdef public int n, nt, neq, npc, nentry, iterations, passes, status
    cdef public int stall
    cdef public bint stop, objective, trace, elastic, curvature, settled, stuck
    cdef public list trail, visited, near
    cdef public double near_tol
    cdef public double rho_e, final_tol
    cdef public double tol, rho, end_error, violation, T
    cdef public double worst, worst_s
    cdef public int worst_arc, worst_c1, worst_c2
    cdef public double x0[4]
    cdef public double target[4]
    cdef public int c1[64]
    cdef public int c2[64]
    cdef public double tau[64]
    cdef public double v1[64]
    cdef public double v2[64]
    cdef public double theta[96]
    cdef double trial[96]
    cdef double B[9216]
    cdef double H[9216]
    cdef public double E[128]
    cdef int entry_arc[128]
    cdef int entry_joint[128]
    cdef public int pc_arc[128]
    cdef public int pc_slot[128]
    cdef public double pc_s[128]
    cdef public double pc_value[128]
    cdef double pc_gx[512]
    cdef double pc_row[12288]
    cdef double eq_row[12288]
    cdef double gl[96]
    cdef double gl_new[96]
    cdef double s_vec[96]
    cdef double y_vec[96]
    cdef double bs[96]
    cdef public double u_eq[128]
    cdef public double u_pc[128]
    cdef double u_slot[256]
    cdef double m4[16]
    cdef double v4[4]
    cdef double lam[4]
    cdef double ell[4]
    cdef double nd_value[2240]
    cdef double nd_s[2240]
    cdef double grad[5]

    cpdef void set_coupling(self, double k)

    @cython.locals(j=cython.int)
    cpdef void set_problem(self, x0, target, bint stop)

    @cython.locals(n=cython.int, i=cython.int)
    cpdef void set_arcs(self, codes1, codes2, taus, values1, values2)

    cpdef list arcs(self)

    @cython.locals(n=cython.int, flow=full_model.Flow, nt=cython.int, i=cython.int, j=cython.int,
                   ne=cython.int, hold=cython.int)
    cdef void _layout(self)

    cdef int _hold1(self, int i)

    @cython.locals(flow=full_model.Flow, T=cython.double, i=cython.int)
    cdef void _store(self)

    @cython.locals(flow=full_model.Flow, n=cython.int, nt=cython.int, j=cython.int, ne=cython.int,
                   err=cython.double, base=cython.int, e=cython.double, c=cython.int,
                   a=cython.int, i=cython.int, code=cython.int, limit=cython.double)
    cdef bint _assemble(self, double* theta, bint refine, bint jac)

    @cython.locals(flow=full_model.Flow, n=cython.int, viol=cython.double, npc=cython.int,
                   i=cython.int, q=cython.int, v=cython.double)
    cdef void _paths(self, bint refine, bint jac)

    @cython.locals(flow=full_model.Flow, lo=cython.int, hi=cython.int, mid=cython.int)
    cdef int _step_at(self, int i, double s)

    @cython.locals(flow=full_model.Flow, k=cython.int, x=cython.p_double)
    cdef double _slot_value(self, int i, int q, double s)

    @cython.locals(flow=full_model.Flow, i=cython.int, q=cython.int, s=cython.double,
                   tau=cython.double,
                   k=cython.int, lo=cython.double, hi=cython.double, g=cython.double,
                   a=cython.double, b=cython.double, x1=cython.double, x2=cython.double,
                   f1=cython.double, f2=cython.double, it=cython.int, best=cython.double,
                   value=cython.double)
    cdef void _refine(self, int c, bint jac)

    @cython.locals(flow=full_model.Flow, J=cython.double, I2=cython.double, k=cython.double,
                   c1=cython.int, c2=cython.int, out=cython.p_double, s=cython.double,
                   c=cython.double, ks=cython.double, kc=cython.double, held1=cython.bint,
                   held2=cython.bint, m1=cython.double, m2=cython.double, j=cython.int,
                   acc1=cython.double, acc2=cython.double, g=cython.double, den=cython.double,
                   g1=cython.double)
    cdef void _hold_gradient(self, int i, double p1, double p2, double w1, double w2,
                             int joint)

    @cython.locals(flow=full_model.Flow, nt=cython.int, i=cython.int, q=cython.int,
                   tau=cython.double, row=cython.p_double, o=cython.int, point=cython.p_double,
                   mode=cython.int, j=cython.int, gx=cython.p_double, extra=cython.double,
                   other=cython.int, joint=cython.int, sign=cython.double, bound=cython.double,
                   col=cython.int, acc=cython.double, r=cython.int, d=cython.double,
                   m=cython.int)
    cdef void _gradient(self, int c, double s)
