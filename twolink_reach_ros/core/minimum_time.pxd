# C types for Cython's compilation of minimum_time.py (pure Python mode), see kernel.py.
#
# minimum_time.py is the one source: it runs as Python, and setup.py
# compiles it with these declarations into the kernel module _minimum_time.
# Every declaration is a C double, int or array where the Python code holds
# a float, an int or a list of a fixed length, and C division checks remain
# on (cdivision off): the same arithmetic. test_kernel.py checks these
# declarations against minimum_time.py.
#
# python: _secant_root, _arc_dual, _arc_nested, _arc_solution (the arc solve's outer
# steps; its inner loop, _arc_newton and Arc.member, is C)

import cython
from twolink_reach_ros.core cimport _arcs as arcs, _faces as faces, _paths as paths

cdef bint _COMPILED
cdef double _INF, _NEWTON, _TIME, _FACE, _FINITE_DIFFERENCE
cdef tuple _NORMAL_U, _NORMAL_Z, _VERTEX

@cython.locals(braking=cython.double, sign=cython.double, square=cython.double,
               peak=cython.double, time=cython.double)
cpdef double double_integrator_time(double v0, double a, double d)

@cython.locals(tol=cython.double, h_lam=cython.double, lam=cython.double,
               horizon=cython.double, a11=cython.double, a12=cython.double,
               a21=cython.double, a22=cython.double, fresh=cython.bint,
               previous=cython.double, rx=cython.double, ry=cython.double,
               size=cython.double, d_lam=cython.double, h_t=cython.double,
               det=cython.double, step_lam=cython.double, step_t=cython.double,
               new_lam=cython.double, new_t=cython.double, s1=cython.double,
               s2=cython.double, norm=cython.double, e1=cython.double, e2=cython.double,
               by_lam=arcs.Member, by_t=arcs.Member, new=arcs.Member)
cdef arcs.Member _arc_newton(arcs.Arc arc, double t_face, arcs.Member member, double dx,
                             double dy, double scale, bint broyden)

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
               dx=cython.double, dy=cython.double, horizon=cython.double, face=faces.Face,
               neighbour=faces.Face, arc=arcs.Arc, member=arcs.Member, path=paths.Path,
               values=cython.double[6], known=cython.bint[6], along=cython.double[2])
cdef tuple _solve(double m, double b, double c, double u0, double z0, double du, double dz,
                  int arc_methods, bint with_path)

@cython.locals(end=cython.int, weight=cython.double, arc=arcs.Arc, sign=cython.double,
               member=arcs.Member, w=cython.double, cone=cython.int, ua=cython.double,
               ub=cython.double, za=cython.double, zb=cython.double, wu=cython.double,
               wz=cython.double, face=faces.Face, profile=paths.Path, out=paths.Path)
cdef paths.Path _face_path(double horizon, int binding, list face_of, list arc_at,
                           double alpha)
