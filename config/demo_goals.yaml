# Goals of `make demo` (the demo executable): absolute configurations [rad] of
# joint1, joint2, sent one after the other to the arm that starts at [0, 0].
# Each is planned from where the previous one ended (every goal here is
# executed: inside R(M*) with the paper's relay, outside with the
# velocity-limited plan, since outside_domain defaults to velocity_limited).
goals:
  - id: phi1-reachable          # displacement (0.8, 1.0): Phi1, in R(M*)
    position: [0.8, 1.0]
  - id: phi2-reachable          # displacement (0.2, 4.0): Phi2, in R(M*)
    position: [1.0, 5.0]
  - id: outside-link1-too-fast  # displacement (2, -2): Phi1, relay breaks max_velocity1
    position: [3.0, 3.0]
  - id: phi2-downwards          # displacement (0.4, -3.0): Phi2, in R(M*)
    position: [3.4, 0.0]
  - id: outside-both-too-fast   # displacement (0, 12): Phi2, relay breaks both limits
    position: [3.4, 12.0]
