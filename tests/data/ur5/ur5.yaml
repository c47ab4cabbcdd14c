# A third-party arm for the tests: the Universal Robots UR5 URDF as it ships upstream (ur5_robot.urdf,
# README.md names the source), with assumed transmission values (not Universal Robots'): stiffness
# 4.0e4 N m/rad on the three big joints and 4.0e3 N m/rad on the wrist, motor inertias of harmonic drives
# reflected to the link, the URDF's effort limits as torque limits (150 and 28 N m), and a home pose with
# the elbow bent.
name: ur5-elastic
description: Universal Robots UR5 (upstream URDF) with assumed elastic joints and motors
joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
home: [0.0, -1.571, 1.571, -1.571, -1.571, 0.0]
groups:
  - {joints: [shoulder_pan_joint], stiffness: 4.0e+4, damping: 20.0}
  - {joints: [shoulder_lift_joint], stiffness: 4.0e+4, damping: 20.0}
  - {joints: [elbow_joint], stiffness: 4.0e+4, damping: 20.0}
  - {joints: [wrist_1_joint], stiffness: 4.0e+3, damping: 2.0}
  - {joints: [wrist_2_joint], stiffness: 4.0e+3, damping: 2.0}
  - {joints: [wrist_3_joint], stiffness: 4.0e+3, damping: 2.0}
motors:
  inertia: [2.0, 2.0, 1.0, 0.2, 0.2, 0.2]
  torque_limit: [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
rigid_body:
  kind: urdf
  path: ur5_robot.urdf
