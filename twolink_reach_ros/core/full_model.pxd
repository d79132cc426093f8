# C types for Cython's compilation of full_model.py (pure Python mode), see kernel.py.
#
# full_model.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _full_model. Every declaration
# is a C double, int or array where the Python code holds a float, an int or a
# list of a fixed length, and C division checks remain on (cdivision off): the
# same arithmetic.

import cython
from libc cimport math          # math.sin and the others: C's, the same as Python's

cdef bint _COMPILED
cdef double _INF
cdef int _NY
cdef double _C[16]
cdef int _A_START[16]
cdef int _A_INDEX[82]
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

@cython.locals(count1=cython.int, count2=cython.int, nz=cython.int, scale=cython.double,
               result=object, end=list, jacobian=list, norm=cython.double,
               m4=cython.double[16],
               b4=cython.double[4], it=cython.int, r=cython.int, c=cython.int,
               biggest=cython.double, alpha=cython.double, reach=cython.double,
               moved=cython.bint, ls=cython.int, trial=list, got=object, e=list,
               trial_norm=cython.double)
cpdef tuple relay_newton(Flow flow, list signs1, list signs2, z, x0, target, int iterations,
                         double tol_end, double tol_accept)

@cython.locals(events=list, nz=cython.int, T=cython.double, codes1=list, codes2=list,
               taus=list, piece1=cython.int, piece2=cython.int, last=cython.double,
               event=tuple, n=cython.int, end=list, jacobian=list, base=cython.int,
               position=cython.int, joint=cython.int, column=cython.int, r=cython.int)
cdef object _relay_end(Flow flow, list signs1, list signs2, int count1, int count2, list z,
                       x0, target)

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
    cdef public double grad[5]
    cdef public double point[28]
    cdef public double x0[4]
    cdef public double phi_end[1024]

    @cython.locals(i=cython.int)
    cpdef void set_arcs(self, int n, codes1, codes2, free1, free2, int ntheta)

    @cython.locals(c1=cython.int, c2=cython.int, m1=cython.double, m2=cython.double)
    cpdef void evaluate(self, int i, double p1, double p2, double w1, double w2, bint jac)

    @cython.locals(J=cython.double, I2=cython.double, k=cython.double, c1=cython.int,
                   c2=cython.int, out=cython.p_double, s=cython.double, c=cython.double,
                   ks=cython.double, kc=cython.double, held1=cython.bint, held2=cython.bint,
                   m1=cython.double, m2=cython.double, j=cython.int, acc1=cython.double,
                   acc2=cython.double, g=cython.double, den=cython.double, g1=cython.double)
    cpdef void hold_gradient(self, int i, double p1, double p2, double w1, double w2,
                             int joint)

    @cython.locals(aug=cython.bint, law=cython.p_double, out=cython.p_double, o=cython.int,
                   col=cython.int, b=cython.int)
    cdef void _rhs(self, int i, double* y, int row, int ny)

    @cython.locals(stages=cython.p_double, stage=cython.p_double, s=cython.int, lo=cython.int,
                   hi=cython.int, j=cython.int, acc=cython.double, a=cython.int)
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
                   h_new=cython.double)
    cdef double _integrate_arc(self, int i, double tau, int ny, double h, bint record)

    @cython.locals(y=cython.p_double, stages=cython.p_double, t=cython.double, lo=cython.int,
                   hi=cython.int, k=cython.int, last=cython.bint, j=cython.int, err=cython.double,
                   idx=cython.int)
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
                   v=cython.double, slot=cython.int, at_end=cython.bint)
    cdef void _sample(self, int i, double t, double* y, int step)

    @cython.locals(i=cython.int, y=cython.p_double, h=cython.double, stages=cython.p_double,
                   dense=cython.p_double, j=cython.int, acc=cython.double, a=cython.int,
                   delta=cython.double, r=cython.int, s=cython.int)
    cpdef void dense_step(self, int idx, int ny)

    @cython.locals(lo=cython.int, hi=cython.int, mid=cython.int)
    cdef int _arc_of(self, int idx)

    @cython.locals(out=cython.p_double, x=cython.double, dense=cython.p_double, j=cython.int)
    cpdef void dense_at(self, int idx, double t, int ny)


@cython.locals(j=cython.int, d=cython.double, k=cython.int, i=cython.int, e=cython.double)
cdef bint _cholesky(double* a, int n, int lda)

@cython.locals(i=cython.int, e=cython.double, k=cython.int)
cdef void _cholesky_solve(double* a, int n, int lda, double* b, int off)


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


cdef class QP:
    cdef public int n, m, meq, nact, its
    cdef double hnp
    cdef public double G[25600]
    cdef double L[25600]
    cdef public double g[160]
    cdef public double rows[81920]
    cdef public double rhs[512]
    cdef public double d[160]
    cdef public double u[512]
    cdef public int active[160]
    cdef int is_active[512]
    cdef double hn[25600]
    cdef double nhn[25600]
    cdef double z[160]
    cdef double r[160]
    cdef double w[160]
    cdef double v[160]
    cdef double kkt[102400]
    cdef double kkt_rhs[320]
    cdef double hn2[25600]

    @cython.locals(n=cython.int, q=cython.int, size=cython.int, kkt=cython.p_double,
                   rhs=cython.p_double, r=cython.int, c=cython.int, a=cython.int, j=cython.int)
    cdef void _polish(self)

    @cython.locals(n=cython.int, chol=cython.p_double, hess=cython.p_double, j=cython.int,
                   d=cython.p_double, added=cython.int, it=cython.int, p=cython.int,
                   worst=cython.double, s=cython.double, scale=cython.double,
                   sign=cython.double, up=cython.double, z=cython.p_double, r=cython.p_double,
                   t1=cython.double, k=cython.int, a=cython.int, t=cython.double,
                   zn=cython.double, t2=cython.double)
    cpdef int solve(self)

    @cython.locals(s=cython.double, i=cython.int)
    cdef double _slack(self, int j)

    @cython.locals(s=cython.double, i=cython.int)
    cdef double _row_norm(self, int j)

    @cython.locals(j=cython.int, a=cython.int)
    cdef void _drop(self, int k)

    @cython.locals(n=cython.int, q=cython.int, chol=cython.p_double, hn=cython.p_double,
                   w=cython.p_double, a=cython.int, j=cython.int, i=cython.int,
                   z=cython.p_double, r=cython.p_double, nhn=cython.p_double, b=cython.int,
                   acc=cython.double, jb=cython.int)
    cdef void _directions(self, int p, double sign)


cdef class Planner:
    cdef public Flow flow
    cdef public QP qp
    cdef public double J, I2, M, a1, a2, k
    cdef public int n, nt, neq, npc, nentry, iterations, passes, status
    cdef public bint stop, objective, trace, elastic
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
    cdef double nd_value[1600]
    cdef double nd_s[1600]

    cpdef void set_coupling(self, double k)

    @cython.locals(j=cython.int)
    cpdef void set_problem(self, x0, target, bint stop)

    @cython.locals(n=cython.int, i=cython.int)
    cpdef void set_arcs(self, codes1, codes2, taus, values1, values2)

    cpdef list arcs(self)

    @cython.locals(n=cython.int, flow=Flow, nt=cython.int, i=cython.int, j=cython.int,
                   ne=cython.int)
    cdef void _layout(self)

    @cython.locals(flow=Flow, T=cython.double, i=cython.int)
    cdef void _store(self)

    @cython.locals(flow=Flow, n=cython.int, nt=cython.int, j=cython.int, ne=cython.int,
                   err=cython.double, base=cython.int, e=cython.double, c=cython.int,
                   a=cython.int, i=cython.int, code=cython.int, limit=cython.double,
                   viol=cython.double, npc=cython.int, q=cython.int, v=cython.double)
    cdef bint _assemble(self, double* theta, bint refine)

    @cython.locals(flow=Flow, lo=cython.int, hi=cython.int, mid=cython.int)
    cdef int _step_at(self, int i, double s)

    @cython.locals(flow=Flow, k=cython.int, x=cython.p_double)
    cdef double _slot_value(self, int i, int q, double s)

    @cython.locals(flow=Flow, i=cython.int, q=cython.int, s=cython.double, tau=cython.double,
                   k=cython.int, lo=cython.double, hi=cython.double, g=cython.double,
                   a=cython.double, b=cython.double, x1=cython.double, x2=cython.double,
                   f1=cython.double, f2=cython.double, it=cython.int, best=cython.double,
                   value=cython.double)
    cdef void _refine(self, int c)

    @cython.locals(flow=Flow, nt=cython.int, i=cython.int, q=cython.int, tau=cython.double,
                   row=cython.p_double, o=cython.int, point=cython.p_double, mode=cython.int,
                   j=cython.int, gx=cython.p_double, extra=cython.double, other=cython.int,
                   joint=cython.int, sign=cython.double, bound=cython.double, col=cython.int,
                   acc=cython.double, r=cython.int, d=cython.double, m=cython.int)
    cdef void _gradient(self, int c, double s)

    @cython.locals(total=cython.double, pen=cython.double, i=cython.int, j=cython.int,
                   c=cython.int)
    cdef double _merit(self)

    @cython.locals(nt=cython.int, col=cython.int, j=cython.int, u=cython.double, c=cython.int)
    cdef void _lagrangian_gradient(self, double* out)

    @cython.locals(qp=QP, nt=cython.int, j=cython.int, col=cython.int, m=cython.int,
                   c=cython.int, i=cython.int, joint=cython.int, bound=cython.double,
                   sign=cython.int, cc=cython.int, ne=cython.int, npc=cython.int,
                   nx=cython.int, r=cython.int)
    cdef void _build_qp(self, bint elastic)

    @cython.locals(nt=cython.int, j=cython.int, col=cython.int)
    cdef void _reset_hessian(self)

    @cython.locals(flow=Flow, i=cython.int, j=cython.int)
    cdef void _clamp(self)

    @cython.locals(nt=cython.int, ne=cython.int, r=cython.int, c=cython.int, acc=cython.double,
                   col=cython.int)
    cdef bint _correct(self)


    @cython.locals(nt=cython.int, col=cython.int, j=cython.int, h=cython.double, r=cython.int,
                   big=cython.double, c=cython.int, v=cython.double, shift=cython.double,
                   attempt=cython.int)
    cdef bint _fd_hessian(self)

    @cython.locals(nt=cython.int, final=cython.double, it=cython.int, status=cython.int,
                   qp=QP, step=cython.double, col=cython.int, umax=cython.double,
                   j=cython.int, c=cython.int, phi0=cython.double, slope=cython.double,
                   i=cython.int, pen=cython.double, alpha=cython.double,
                   accepted=cython.bint, ls=cython.int, phi=cython.double, sb=cython.double,
                   sy=cython.double, r=cython.int, acc=cython.double, damp=cython.double,
                   sr=cython.double, exact=cython.bint, poor=cython.int, reach=cython.double, gain=cython.double,
                   slow=cython.int, last_step=cython.double)
    cpdef int sqp(self, int max_iter, double tol_end)

    @cython.locals(flow=Flow, n=cython.int, lam=cython.p_double, m_end=cython.int,
                   i=cython.int, c=cython.int, j=cython.int, first=cython.int, last=cython.int,
                   ell=cython.p_double, r=cython.int, acc=cython.double, m=cython.int,
                   k=cython.int, sk=cython.double, a=cython.int, slot=cython.int)
    cpdef double certify(self)

    @cython.locals(flow=Flow, c1=cython.int, c2=cython.int, b1=cython.double,
                   b2=cython.double, held1=cython.bint, held2=cython.bint, at1=cython.bint,
                   at2=cython.bint, v=cython.int, s1=cython.int, s2=cython.int, acc=tuple,
                   e1=cython.double, e2=cython.double, ks=cython.double, kc=cython.double,
                   sgn=cython.int)
    cdef void _needles(self, int i, double s, double p1, double p2, double w1, double w2,
                       double* lam)

    @cython.locals(slot=cython.int)
    cdef void _record(self, double value, int i, double s, int s1, int s2)

    @cython.locals(signature=tuple, best=cython.int, value=cython.double, slot=cython.int,
                   i=cython.int, s1=cython.int, s2=cython.int)
    cdef bint _pick(self, list banned)

    @cython.locals(banned=list, pending=tuple, last=cython.int, rnd=cython.int,
                   status=cython.int, worst=cython.double, touched=cython.int, c=cython.int)
    cpdef int solve(self, int rounds, double tol_end, double needle)

    @cython.locals(flow=Flow, j=cython.int, n=cython.int, err=cython.double, e=cython.double,
                   viol=cython.double, c=cython.int, arcs=list, start=cython.double,
                   i=cython.int, m1=cython.double, m2=cython.double, steps=list,
                   idx=cython.int, row=list, r=cython.int, T=cython.double, m=cython.int,
                   t=cython.double, q=cython.int, v=cython.double, held=cython.bint)
    cpdef Trajectory trajectory(self, double tol)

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

    @cython.locals(best=cython.int, big=cython.double, c=cython.int)
    cdef bint _touch(self)

    @cython.locals(best=cython.int, big=cython.double, c=cython.int)
    cdef bint _violated(self)

    @cython.locals(i=cython.int, q=cython.int, s=cython.double, flow=Flow, x=cython.int,
                   j=cython.int, code=cython.int, joint=cython.int)
    cdef void _touch_at(self, int best)

    @cython.locals(n=cython.int, tau=cython.double, eps=cython.double, at=cython.int,
                   split=cython.bint, shift=cython.int, j=cython.int)
    cdef void _insert(self, int i, double s, int c1, int c2)


@cython.locals(col=cython.int, piv=cython.int, big=cython.double, r=cython.int, c=cython.int,
               t=cython.double, f=cython.double, acc=cython.double)
cdef bint _solve4(double* m, double* b)

@cython.locals(col=cython.int, piv=cython.int, big=cython.double, r=cython.int, c=cython.int,
               t=cython.double, f=cython.double, acc=cython.double)
cdef bint _gauss(double* m, double* b, int n, int lda)
