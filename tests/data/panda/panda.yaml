# A third-party arm for the tests: the Franka Emika Panda URDF as it ships upstream (panda.urdf, README.md
# names the source), the two finger joints locked at 0.02 m, with assumed transmission values (not Franka's):
# equal joint stiffness 7000 N m/rad, reflected motor inertias 0.61 kg m^2 (joints 1-4) and 0.21 kg m^2
# (joints 5-7) in link coordinates, the URDF's effort limits as torque limits, and the usual ready pose as home.
name: panda-equal-stiffness
description: Franka Emika Panda (upstream URDF, fingers locked) with equal joint stiffness and assumed motors
joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
home: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
groups:
  - {joints: [panda_joint1], stiffness: 7000.0, damping: 5.0}
  - {joints: [panda_joint2], stiffness: 7000.0, damping: 5.0}
  - {joints: [panda_joint3], stiffness: 7000.0, damping: 5.0}
  - {joints: [panda_joint4], stiffness: 7000.0, damping: 5.0}
  - {joints: [panda_joint5], stiffness: 7000.0, damping: 5.0}
  - {joints: [panda_joint6], stiffness: 7000.0, damping: 5.0}
  - {joints: [panda_joint7], stiffness: 7000.0, damping: 5.0}
motors:
  inertia: [0.61, 0.61, 0.61, 0.61, 0.21, 0.21, 0.21]
  torque_limit: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
rigid_body:
  kind: urdf
  path: panda.urdf
  locked: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}
