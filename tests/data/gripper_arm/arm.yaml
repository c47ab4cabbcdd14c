# A 7-joint arm with a gripper, for the tests: the URDF as it ships (the fingers are locked), seven
# single joints of equal stiffness, a light wrist, and a home pose (q = 0 is outside joint 4's range).
name: gripper-arm
description: 7-joint arm with a two-finger gripper (fingers locked), equal joint stiffness
joints: [arm_joint1, arm_joint2, arm_joint3, arm_joint4, arm_joint5, arm_joint6, arm_joint7]
home: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
groups:
  - {joints: [arm_joint1], stiffness: 5000.0, damping: 5.0}
  - {joints: [arm_joint2], stiffness: 5000.0, damping: 5.0}
  - {joints: [arm_joint3], stiffness: 5000.0, damping: 5.0}
  - {joints: [arm_joint4], stiffness: 5000.0, damping: 5.0}
  - {joints: [arm_joint5], stiffness: 5000.0, damping: 5.0}
  - {joints: [arm_joint6], stiffness: 5000.0, damping: 5.0}
  - {joints: [arm_joint7], stiffness: 5000.0, damping: 5.0}
motors:
  inertia: [0.4, 0.4, 0.4, 0.4, 0.1, 0.1, 0.1]
  torque_limit: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
rigid_body:
  kind: urdf
  path: arm.urdf
  locked: {finger_joint1: 0.02}
