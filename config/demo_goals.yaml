# Goals of `make demo` (the demo executable), sent one after the other to the arm
# that starts at [0, 0]: joint angles [rad] of joint1, joint2 in the convention
# below (relative: q2 = phi2 - phi1, as the nodes of config/params.yaml use).
# Each is planned from where the previous one ended (every goal here is
# executed: inside R(M*) with the paper's relay, outside with the
# velocity-limited plan, since outside_domain defaults to velocity_limited).
# The comments give the displacement in the paper's absolute angles phi.
joint2_angle: relative
goals:
  - id: phi1-reachable          # phi (0, 0) -> (0.8, 1.0): Phi1, in R(M*)
    position: [0.8, 0.2]
  - id: phi2-reachable          # phi -> (1.0, 5.0), by (0.2, 4.0): Phi2, in R(M*)
    position: [1.0, 4.0]
  - id: outside-link1-too-fast  # phi -> (3.0, 3.0), by (2, -2): Phi1, relay breaks max_velocity1
    position: [3.0, 0.0]
  - id: phi2-downwards          # phi -> (3.4, 0.0), by (0.4, -3.0): Phi2, in R(M*)
    position: [3.4, -3.4]
  - id: outside-both-too-fast   # phi -> (3.4, 12.0), by (0, 12): Phi2, relay breaks both limits
    position: [3.4, 8.6]
