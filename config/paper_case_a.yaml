# The paper's arm (4.31) with the dimensionless velocity limits of (4.33) (A): a1 = 1, a2 = 5.4,
# converted to rad/s: a_phys = a / sqrt(m2 L^2 / M2^0) = a * sqrt(0.1).
/**:
  ros__parameters:
    link_length: 1.0        # m
    link2_mass: 10.0        # kg
    inertia1: 3.3333333333333335   # kg m^2 (10/3)
    inertia2: 3.3333333333333335   # kg m^2 (10/3)
    max_torque1: 2.0        # N m
    max_torque2: 1.0        # N m
    max_velocity1: 0.31622776601683794   # rad/s
    max_velocity2: 1.707629936490925   # rad/s
    com_offset: 0.0         # m: link 2's centre of mass off joint 2 (0: balanced, the paper)
    joint2_angle: absolute  # the paper's phi2 (section 2), not the joint angle
