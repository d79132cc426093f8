# Default parameters of every node: the paper's arm (4.31), velocity limits (4.33) (A).
/**:
  ros__parameters:
    link_length: 1.0        # m
    link2_mass: 10.0        # kg
    inertia1: 3.3333333333333335   # kg m^2
    inertia2: 3.3333333333333335   # kg m^2
    max_torque1: 2.0        # N m
    max_torque2: 1.0        # N m
    max_velocity1: 0.31622776601683794   # rad/s
    max_velocity2: 1.707629936490925     # rad/s
    com_offset: 0.0         # m: link 2's centre of mass off joint 2 (0: balanced, the paper)
    joint_names: [joint1, joint2]
    joint2_angle: relative  # q2 = phi2 - phi1, as URDF joints and ros2_control measure
