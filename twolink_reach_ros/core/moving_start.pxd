# C types for Cython's compilation of moving_start.py (pure Python mode), see kernel.py.
#
# moving_start.py is the one source: it runs as Python, and setup.py compiles
# it with these declarations into the kernel module _moving_start. Every
# declaration is a C double where the Python code holds a float, and C
# division checks remain on (cdivision off): the same arithmetic.
# test_kernel.py checks these declarations against moving_start.py.
#
# python: StartVelocityError, StopPlan, plan_stop (a refusal,
# and the plans that are not the planner's loop)

import cython

@cython.locals(first=cython.double, second=cython.double, limit1=cython.double,
               limit2=cython.double)
cpdef tuple check_start_velocity(parameters, velocity)

@cython.locals(tau=cython.double, w1=cython.double, w2=cython.double, b=cython.double,
               c=cython.double, z0=cython.double, u0=cython.double, d1=cython.double,
               d2=cython.double)
cpdef tuple _dimensionless(parameters, start, start_velocity, target)

@cython.locals(u0=cython.double, z0=cython.double, du=cython.double, dz=cython.double,
               m=cython.double, t_unc=cython.double, b=cython.double, c=cython.double,
               T=cython.double, T_planned=cython.double, attainable=cython.bint,
               bounds=list, rates=list)
cpdef plan_from_state(parameters, start, start_velocity, target)

@cython.locals(u0=cython.double, z0=cython.double, du=cython.double, dz=cython.double,
               x=cython.double, y=cython.double, u_end=cython.double, z_end=cython.double,
               error=cython.double)
cpdef void check_end(list bounds, list rates, tuple problem, double reach, tuple state)
