name: bench-3
description: a coupled pair with a matrix coupling and a single joint, stiffer, lighter
joints: [a, b, c]
groups:
  - joints: [a, b]
    coupling: [[1.0, 0.0], [0.5, 1.0]]
    stiffness: [[5200.0, 600.0], [600.0, 3900.0]]
    damping: [[2.5, 0.2], [0.2, 1.8]]
  - joints: [c]
    stiffness: 1500.0
    damping: 0.8
motors:
  inertia: [0.05, 0.04, 0.03]
  torque_constant: [3.0, 2.5, 2.0]
  torque_limit: [30.0, 25.0, 20.0]
  friction: {coulomb: [0.8, 0.7, 0.5], viscous: [0.6, 0.5, 0.4], load: [0.02, 0.02, 0.02], stick_velocity: 1.0e-3}
rigid_body:
  kind: constant
  mass_matrix: [[0.40, 0.05, 0.0], [0.05, 0.20, 0.02], [0.0, 0.02, 0.10]]
  gravity_amplitude: [9.0, 3.0, 1.0]
