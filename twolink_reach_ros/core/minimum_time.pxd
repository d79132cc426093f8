# C types for Cython's compilation of minimum_time.py (pure Python mode).
#
# minimum_time.py is the one source: it runs as Python, and setup.py compiles
# it with these declarations into the kernel module _minimum_time (kernel.py).
# Nothing here changes what the code computes: every declaration is a C
# double, int or array where the Python code holds a float, an int or a list
# of a fixed length, and C division checks remain on (cdivision off), so a
# division by zero raises as in Python.

import cython

cdef bint _COMPILED
cdef double _INF, _NEWTON, _TIME, _FACE, _SEGMENT, _SWITCH, _ARC_CASE, _FINITE_DIFFERENCE
cdef int _V, _H, _S, _D, _F, _E, _U, _R, _P, _C, _N, _CASE_COUNT
cdef tuple _CASE_LEFT, _CASE_RIGHT, _CASE_TOP, _NORMAL_U, _NORMAL_Z, _VERTEX

@cython.locals(braking=cython.double, sign=cython.double, square=cython.double,
               peak=cython.double, time=cython.double)
cpdef double double_integrator_time(double v0, double a, double d)


cdef class Face:
    cdef public int n
    cdef public double first, second
    cdef double ss[7]
    cdef double aa[7]
    cdef double tt[7]

    cdef void _set(self, int f, double m, double b, double c, double u0, double z0)

    @cython.locals(i=cython.int)
    cdef void _put(self, double a, double s, double tau)

    @cython.locals(k=cython.int, i=cython.int, s=cython.double, tau=cython.double,
                   value=cython.double, start=cython.double, rate=cython.double,
                   gap=cython.double)
    cdef int _hull(self, double horizon, double* hs, double* ha, double* ht, double* hx,
                   double* hd)

    @cython.locals(total=cython.double)
    cpdef tuple value(self, double horizon)

    @cython.locals(hs=cython.double[7], ha=cython.double[7], ht=cython.double[7],
                   hx=cython.double[7], hd=cython.double[7], count=cython.int, i=cython.int,
                   total=cython.double, first=cython.double, second=cython.double,
                   low=cython.double, d_low=cython.double, high=cython.double,
                   d_high=cython.double, tau=cython.double)
    cpdef double area(self, double horizon)

    @cython.locals(hs=cython.double[7], ha=cython.double[7], ht=cython.double[7],
                   hx=cython.double[7], hd=cython.double[7], count=cython.int, i=cython.int,
                   high=cython.double, last=cython.double)
    cpdef void profile(self, double horizon, Path path)

    @cython.locals(value=cython.double, first=cython.double, second=cython.double,
                   tol=cython.double, low=cython.double, t=cython.double, high=cython.double,
                   rest=cython.double, disc=cython.double, guess=cython.double)
    cpdef double bound(self, double target, double t_low, double scale)


@cython.locals(face=Face)
cdef Face _face(int f, double m, double b, double c, double u0, double z0)

@cython.locals(total=cython.double, i=cython.int)
cdef double _integral(double* ts, double* vs, int n)

@cython.locals(total=cython.double, i=cython.int, t0=cython.double, t1=cython.double,
               a=cython.double, e=cython.double)
cdef double _partial_integral(double* ts, double* vs, int n, double low, double high)

cdef class Path:
    cdef public int n
    cdef double breaks[65]
    cdef double ru[64]
    cdef double rz[64]

    cpdef void append(self, double end, double rate_u, double rate_z)

    @cython.locals(n=cython.int, i=cython.int)
    cpdef tuple lists(self)

    @cython.locals(i=cython.int)
    cpdef void negate(self)


cdef int CAPACITY

@cython.locals(path=Path, i=cython.int)
cdef Path _path_of(list breaks, list rates_u, list rates_z)

@cython.locals(count=cython.int, at=cython.int[4], weights=cython.double[16], k=cython.int,
               i=cython.int, p0=Path, p1=Path, p2=Path, p3=Path, path=Path,
               end=cython.double, ru=cython.double, rz=cython.double, a=cython.double,
               e=cython.double)
cdef void _combine(list parts, double horizon, Path out)

@cython.locals(out=Path, beta=cython.double)
cdef Path _blend(Path first, Path second, double alpha)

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
cdef tuple _controls(Path path, double m, double scale)

@cython.locals(u=cython.double, z=cython.double, x=cython.double, y=cython.double,
               a=cython.double, e=cython.double, h=cython.double, i=cython.int)
cpdef tuple end_state(double u0, double z0, list bounds, list rates)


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
    cdef double s_ra, s_fb, s_pa, s_pb, s_t1, s_t2

    @cython.locals(m=cython.double, y0=cython.double, tp=cython.double, b=cython.double,
                   half=cython.double, q1=cython.double, q2=cython.double)
    cdef void _leader(self, double horizon)

    @cython.locals(r=cython.double, k=cython.double, c=cython.double, g0=cython.double,
                   depth=cython.double, cap=cython.double, x0=cython.double,
                   sg=cython.double, mu=cython.double, q=cython.double, a0=cython.double,
                   a1=cython.double, b0=cython.double, b2=cython.double, t1=cython.double,
                   t2=cython.double, known1=cython.bint, known2=cython.bint,
                   c0=cython.double, c1=cython.double, d0=cython.double, d2=cython.double,
                   pa0=cython.double, pa1=cython.double, pb0=cython.double,
                   pb2=cython.double, mid=cython.double, e11=cython.double,
                   e12=cython.double, e21=cython.double, e22=cython.double,
                   f1=cython.double, f2=cython.double, det=cython.double,
                   tm_rest=cython.double)
    cdef bint _solve_case(self, int left, int right, int top, double lam, double horizon)

    @cython.locals(left=cython.int, right=cython.int, top=cython.int, ra=cython.double,
                   fb=cython.double, pa=cython.double, pb=cython.double, t1=cython.double,
                   t2=cython.double, r=cython.double, depth=cython.double,
                   cap=cython.double, x0=cython.double, rise_end=cython.double,
                   fall_start=cython.double, eps=cython.double, th=cython.double,
                   th2=cython.double, loose=cython.double, mu=cython.double,
                   on_plateau0=cython.bint, on_plateau1=cython.bint, slack0=cython.double,
                   slack1=cython.double, m1=cython.double, m2=cython.double, member=Member)
    cdef Member _check(self, int case, double lam, double horizon)

    @cython.locals(hint=cython.int, case=cython.int, found=Member)
    cpdef Member member(self, double lam, double horizon)

    @cython.locals(ts=cython.double[8], xs=cython.double[8], n=cython.int, t1=cython.double,
                   t2=cython.double, deficit=cython.double)
    cdef void _finish(self, Member member)

    @cython.locals(r=cython.double, depth=cython.double, x0=cython.double,
                   horizon=cython.double, case=cython.int, left=cython.int,
                   right=cython.int, top=cython.int, ra=cython.double, fb=cython.double,
                   n=cython.int, i=cython.int)
    cdef int _tracker(self, Member member, double* ts, double* xs)

    @cython.locals(ts=cython.double[16], xs=cython.double[16], horizon=cython.double,
                   n=cython.int, i=cython.int, j=cython.int, k=cython.int,
                   knots=cython.double[24], count=cython.int, extra=cython.int,
                   t=cython.double, out=Path, c=cython.double, x_prev=cython.double,
                   y_prev=cython.double, x=cython.double, g=cython.double, y=cython.double,
                   h=cython.double)
    cpdef Path path(self, Member member)


cdef double _between(double t0, double v0, double t1, double v1, double t)


@cython.locals(tol=cython.double, h_lam=cython.double, lam=cython.double,
               horizon=cython.double, a11=cython.double, a12=cython.double,
               a21=cython.double, a22=cython.double, fresh=cython.bint,
               previous=cython.double, rx=cython.double, ry=cython.double,
               size=cython.double, d_lam=cython.double, h_t=cython.double,
               det=cython.double, step_lam=cython.double, step_t=cython.double,
               new_lam=cython.double, new_t=cython.double, s1=cython.double,
               s2=cython.double, norm=cython.double, e1=cython.double, e2=cython.double,
               by_lam=Member, by_t=Member, new=Member)
cdef Member _arc_newton(Arc arc, double t_face, Member member, double dx, double dy,
                        double scale, bint broyden)

cpdef tuple solve(double m, double b, double c, double u0, double z0, double du, double dz,
                  int arc_methods=*)

cpdef tuple minimum_time(double m, double b, double c, double u0, double z0, double du,
                         double dz)

@cython.locals(times=list, names=list, i=cython.Py_ssize_t, T=cython.double)
cpdef tuple rest_minimum_times(double m, double b, double c, list du, list dz)

cpdef tuple plan(double m, double b, double c, double u0, double z0, double du, double dz)

@cython.locals(t_stop=cython.double, t_face=cython.double, t_z=cython.double,
               size=cython.double, stop_u=cython.double, stop_z=cython.double,
               binding=cython.int, least=cython.double, face_tol=cython.double,
               newton=cython.double, f=cython.int, nu=cython.double, nz=cython.double,
               target=cython.double, slack=cython.double, scale=cython.double,
               tangent_u=cython.double, tangent_z=cython.double, end=cython.int,
               cone=cython.int, fa=cython.int, fb=cython.int, shift_u=cython.double,
               shift_z=cython.double, ua=cython.double, ub=cython.double,
               za=cython.double, zb=cython.double, target_t=cython.double,
               width=cython.double, alpha=cython.double, sign=cython.double,
               dx=cython.double, dy=cython.double, horizon=cython.double, face=Face,
               arc=Arc, member=Member, path=Path, values=cython.double[6],
               known=cython.bint[6], along=cython.double[2])
cdef tuple _solve(double m, double b, double c, double u0, double z0, double du, double dz,
                  int arc_methods, bint with_path)

@cython.locals(end=cython.int, weight=cython.double, w=cython.double, cone=cython.int,
               ua=cython.double, ub=cython.double, za=cython.double, zb=cython.double,
               wu=cython.double, wz=cython.double, profile=Path, out=Path)
cdef Path _face_path(double horizon, int binding, list faces, list arcs, double alpha)
