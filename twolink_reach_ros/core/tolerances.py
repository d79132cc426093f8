"""
Every named tolerance of the package, in one place (pure: no ROS).

Relative tolerances are dimensionless; absolute ones carry their unit in
the name's comment. The planner's tolerances are rounding-level: the
mathematics is exact, they only absorb floating-point error. The node
defaults (goal and trajectory checks) are physical and can be changed with
parameters; the values here are the defaults of those parameters.
"""

#: Relative difference of the two squared minimum times (3.3), (3.6) under
#: which a target lies on a half-line Phi0 (3.8).
PHI0 = 1e-12

#: Relative slack on the velocity limits (2.5): a peak within it counts as
#: within the limit (targets exactly on the boundary of R(M*)).
VELOCITY = 1e-12

#: Relative tolerance of T_v == T* (``min_time_attainable``).
ATTAINABLE = 1e-9

#: Relative difference of two times that counts as none.
TIME = 1e-12

#: Absolute rounding slack of dimensionless rates (of the velocity bounds).
ROUNDING = 1e-15

#: Relative length (of the half time) under which a velocity-path segment is
#: merged into its neighbour.
SEGMENT = 1e-12

#: Relative residual at which Newton's method on the piecewise-quadratic
#: equations of the velocity-limited planner has converged, and the looser
#: one at which its last iterate is still accepted.
NEWTON = 1e-14
NEWTON_ACCEPT = 1e-11

#: Relative step of the finite differences of Newton's Jacobian.
FINITE_DIFFERENCE = 1e-7

#: Relative slack of the admissibility checks of velocity paths (rates and
#: the velocity parallelogram).
ADMISSIBLE = 1e-12

#: Relative slack of the face test of the velocity-limited planner.
FACE = 1e-11

#: Relative slack (of the horizon) of the case conditions of the arc family
#: from a moving start: turns, crossings and caps in their order.
ARC_CASE = 1e-12

#: Relative end error (of the motion's reach: 1 rad + the displacement +
#: the velocity limits times T) beyond which a plan from a moving start is
#: refused rather than executed: the mathematics reaches the target up to
#: rounding (1e-12 measured), so this only catches a failure.
END_STATE = 1e-9

#: Relative change of a torque that counts as a switching.
SWITCH = 1e-12

#: A start velocity beyond a limit (2.5) by at most this (relative) is taken
#: as at the limit; beyond it the start is an error (issue "From any state").
START_VELOCITY = 1e-9

#: Largest |angle| accepted (rad): far beyond any arm, far below float overflow.
MAX_ANGLE = 1e15

#: The resolution of a trajectory's time_from_start (s): builtin_interfaces/Duration
#: counts whole nanoseconds. Each point is stamped with its instant rounded to it;
#: switching instants that round to the same nanosecond are one point (the segments
#: between them merge into the next), so every point is the motion's exact state
#: within half of it of its stamp (core/sampling.py, docs/real-arm.md).
TRAJECTORY_RESOLUTION = 1e-9

#: Trajectory samples closer than this to a switching instant are dropped
#: (s): 1 us, far above the resolution of time_from_start.
MIN_POINT_SPACING = 1e-6

#: The share of ``preempt_lead`` that a streamed target's trajectory keeps for its way to
#: the arm: a plan done later than the rest of the lead after now is not sent while the
#: arm moves (it could reach the arm after its switch instant, where the plan it replaces
#: may have ended, or after its own end, where JTC drops it), and a plan from rest is
#: stamped a whole lead after the instant it was done.
TRANSPORT_SHARE = 0.5

#: Defaults of the nodes' physical tolerances (parameters of the same name).
GOAL_TOLERANCE = 1e-3               # rad, per joint (JTC constraints.<joint>.goal)
STOPPED_VELOCITY_TOLERANCE = 0.01   # rad/s (JTC constraints.stopped_velocity_tolerance)
GOAL_TIME_TOLERANCE = 1.0           # s (JTC constraints.goal_time)
TRAJECTORY_START_TOLERANCE = 1e-3   # rad: a trajectory's first point vs. the simulated state

#: The full model (full_structure.py, full_planner.py), dimensionless (2.6):
#: the end conditions' residual at which the SQP has converged (rad and the
#: dimensionless velocities), and the largest end error and velocity excess
#: (relative) of the final integration a plan may have (else it is refused).
FULL_END = 1e-11
FULL_END_ACCEPT = 1e-9
VELOCITY_FULL = 1e-9
#: The relative tolerance of the final integration (DOP853), which the
#: motion's dense output carries.
FULL_INTEGRATION = 1e-12
#: The maximum principle holds when no needle variation lowers the
#: Lagrangian by more than this per unit of its length (Hamiltonian
#: normalised to -1: a relative rate of T).
FULL_NEEDLE = 1e-4
#: The rounds of sequence changes (full_structure.Planner.solve) per candidate.
FULL_ROUNDS = 30
#: A candidate whose SQP finds no motion of its sequence in more rounds than this
#: in a row (each round's change of the sequence at the worst violation undoing none
#: of it) is given up: on the benchmark's 50 problems on the paper's arm, of the 58
#: candidates with more such rounds in a row 57 ended with no motion and one with a
#: motion slower than the plan, and they took a third of the time; one with 11 gave
#: the plan.
FULL_STALL_ROUNDS = 12
#: A candidate's SQP whose iterate comes this near (relative to 1 + T, in every
#: duration and free torque) to a solution on the way of an earlier certified search,
#: of the same sequence, ends there (full_structure.Planner.solve: status 5).
FULL_VISITED_NEAR = 1e-6
#: The continuation in the coupling (full_planner.py): its first steps (of
#: k / FULL_STEPS), the rounds of sequence changes at each, and the halved
#: steps it may take before it gives up.
FULL_STEPS = 8
FULL_STEP_ROUNDS = 12
FULL_STEP_FAILURES = 6
#: The continuation in the coupling of the full model's relay (full_domain.py):
#: its steps from the balanced relay (k = 0) to k = d / L.
FULL_RELAY_STEPS = 4
#: The relative tolerance of the integrations while the full model's
#: planner searches (the sequence and its SQP), and the SQP iterations that
#: polish its solution at FULL_INTEGRATION afterwards.
FULL_SEARCH_INTEGRATION = 1e-10
FULL_POLISH = 40
#: Two motions of the full model's search whose T are this near (relative)
#: are as fast: the certified one is kept (else the faster), and the search
#: ends there (a tenth of the accuracy the tests hold T to against a
#: transcription; an uncertified motion a few 1e-6 faster would send it on
#: to the fallback, hundreds of ms).
FULL_SAME = 1e-5
#: The full model's fallback (full_planner.py), where no candidate of the
#: search gives a motion: a coarse direct transcription (CasADi and IPOPT)
#: on these many intervals (the finer where the coarser's sequence gives no
#: motion), IPOPT's iterations, and how near (relative) a
#: torque is to its bound where its sequence is read off as a bang (and a
#: velocity to its limit, at both ends of an interval, as a hold).
FULL_FALLBACK_INTERVALS = (48, 96)
FULL_FALLBACK_ITERATIONS = 500
FULL_FALLBACK_ON_BOUND = 1e-4
#: A free-torque arc of a solved motion whose link velocity stays this close to its limit
#: (relative) is read as holding it (full_planner._held_chains): a chain of the coarse
#: grid's free torques along a limit leaves it by up to about 8e-3 between its touches;
#: the wider band only where the first gave no faster motion (a balanced candidate's
#: constant free torque along a limit strays up to 3e-2 from it).
FULL_CHAIN_BANDS = (1e-2, 3e-2)
#: ... read again from the faster motion it gave, at most this many times in all.
FULL_CHAIN_PASSES = 2

#: The longest spacing of a full model's trajectory points, as a fraction of the arm's
#: time scale sqrt(m2 L^2 / M2^0) (2.6) (sampling.full_sample_period): 32 ms on the
#: paper's arm. JTC's quintic spline through them follows the motion within
#: FULL_INTERPOLATION (rad; measured: 2e-9, the points' nanosecond stamps, up to twice
#: this spacing; test_full_api.py).
FULL_SAMPLE_FRACTION = 0.01
FULL_INTERPOLATION = 1e-8
#: The efforts of those points, interpolated linearly as JTC does, follow the full
#: model's torques within this fraction of each torque limit away from the switchings
#: (measured: 5.6e-4 with d at 0.6 sqrt(I2 / m2), where M2 holds link 1's velocity, 9e-5
#: at 0.3; the error falls with the square of the spacing; test_full_api.py).
FULL_EFFORT = 1e-3
