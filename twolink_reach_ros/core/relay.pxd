# C types for Cython's compilation of relay.py (pure Python mode), see kernel.py.
#
# relay.py is the one source: it runs as Python, and setup.py compiles it
# with these declarations into the kernel module _relay. Every declaration
# is a C double or int where the Python code holds a float or an int, and
# C division checks remain on (cdivision off): the same arithmetic.
# test_kernel.py checks these declarations against relay.py.
#
# python: TargetError, _checked_configuration, decoupled_squares, RelayPlan.region,
# RelayPlan.alpha, RelayPlan.k, RelayPlan.motion, RelayPlan._segments,
# RelayPlan.switching_times, RelayPlan.torque_values, RelayPlan._switchings,
# RelayPlan.peak_velocity, RelayTable, relay_table (numpy's side of the table, a refusal's
# reasons, and what a plan builds when first asked for)

import cython
# math.sqrt and math.isfinite: C's (the same IEEE functions Python calls)
from libc cimport math

cdef double MAX_ANGLE, _PHI0, _NAN
cdef tuple REGION_NAMES

@cython.locals(first=object, second=object)
cpdef tuple check_configuration(name, values, unit=*, limit=*)

cdef int _region_code(double s_psi, double s_2, double tolerance)

cpdef str region_of(double s_psi, double s_2, double tolerance=*)


cdef class RelayPlan:
    cdef public object parameters, start, target, gamma
    cdef public double T
    cdef int _code, _region, _alpha, _k
    cdef double _t0, _t1, _t2, _T, _a, _e, _w1, _w2
    cdef object _motion, _switching


@cython.locals(p=object, plan=RelayPlan)
cpdef RelayPlan plan_relay(parameters, start, target, gamma=*)

@cython.locals(psi=cython.double, s_psi=cython.double, s_2=cython.double,
               scale=cython.double, sign_psi=cython.double, sign_2=cython.double,
               t0=cython.double, T=cython.double, inv_J=cython.double, inv_I2=cython.double,
               region=cython.int, m1=cython.double, t1=cython.double, gm=cython.double)
cdef void _relay(RelayPlan plan, double J, double I2, double M, double tau, double d1,
                 double d2, double g)

@cython.locals(h1=cython.double, h2=cython.double, h3=cython.double, h4=cython.double,
               v1=cython.double, v2=cython.double, w1=cython.double, w2=cython.double)
cdef void _peaks(RelayPlan plan, double t1, double t2, double a1, double b1, double a2,
                 double b2, double a3, double b3, double inv_J, double inv_I2, double tau)

@cython.locals(i=cython.Py_ssize_t, x=cython.double, y=cython.double)
cdef void _relay_rows(RelayPlan plan, double J, double I2, double M, double tau, double g,
                      double[::1] d1, double[::1] d2, signed char[::1] region,
                      signed char[::1] alpha, signed char[::1] k, double[::1] T,
                      double[::1] w1, double[::1] w2)
