# medical-7dof: a documented stand-in for the DLR medical robot of [LeTien2007].
#
# Published: seven joints; joint 1 alone; the pairs 2-3, 4-5, 6-7 coupled by differential
# gears (T of eq. 3); about 10 kg; for the pair 4-5 the values of Table I. Not published:
# geometry, masses and the other joints' parameters. This file and medical-7dof.urdf
# build a consistent model; docs/medical-7dof.md gives the reasoning.
#
# Rigid body (medical-7dof.urdf): pitch/roll pairs, 10.2 kg moving mass. Joint 4 carries
# at most 17.7 N m of gravity (Table I: 18.076) and M_44 reaches 0.74 kg m^2 with the
# forearm stretched (Table I: 0.6807, 8.6 % above).
#
# Pair 4-5: exactly testbed-45 (Table I diagonals, our coupling model).
# Pair 2-3 (shoulder): carries the whole arm, 2.5 times joint 4's gravity (45 N m at
# joint 2): motors, gears and stiffness scaled by 2 from the pair 4-5 (harmonic drives
# one size up: stiffness and rotor inertia grow together, so the motor-to-link
# frequency ratio stays), friction by 2 (proportional to the gear size), torque limit
# by 2.
# Pair 6-7 (wrist): small loads, scaled by 0.5 (one size down).
# Joint 1: a single LWR-III-like joint with a harmonic drive, no differential: stiffness
# 6000 N m/rad, damping 8 N m s/rad (the pair 2-3's k/d ratio), motor inertia in link
# coordinates 0.6 kg m^2 (J/k as joint 4), friction and limit as one shoulder motor.
name: medical-7dof
description: Stand-in for the 7-DOF DLR medical robot (pairs 2-3, 4-5, 6-7 by differential gears)
joints: [j1, j2, j3, j4, j5, j6, j7]
groups:
  - joints: [j1]
    stiffness: 6000.0
    damping: 8.0
  - joints: [j2, j3]
    coupling: differential
    stiffness: [[5952.0, -1769.4], [-1769.4, 5630.0]]
    damping: [[7.78, -0.6], [-0.6, 2.0]]
  - joints: [j4, j5]
    coupling: differential
    stiffness: [[2976.0, -884.7], [-884.7, 2815.0]]
    damping: [[3.89, -0.3], [-0.3, 1.0]]
  - joints: [j6, j7]
    coupling: differential
    stiffness: [[1488.0, -442.35], [-442.35, 1407.5]]
    damping: [[1.945, -0.15], [-0.15, 0.5]]
motors:
  inertia: [0.6, 0.2984, 0.2984, 0.1492, 0.1492, 0.0746, 0.0746]
  torque_constant: [10.0, 10.0, 10.0, 5.0, 5.0, 2.5, 2.5]
  torque_limit: [80.0, 80.0, 80.0, 40.0, 40.0, 20.0, 20.0]
  friction:
    coulomb: [3.8922, 3.8922, 3.8922, 1.9461, 1.9461, 0.97305, 0.97305]
    viscous: [3.491, 3.491, 3.491, 1.7455, 1.7455, 0.87275, 0.87275]
    load: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    stick_velocity: 1.0e-3
rigid_body:
  kind: urdf
  path: medical-7dof.urdf
