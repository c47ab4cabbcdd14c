# A third-party arm for the tests: bullet3's KUKA LBR iiwa URDF (model.urdf) with assumed transmission
# values (not KUKA's): equal joint stiffness, rotor inertias in link coordinates, 12 N m wrist limits.
name: iiwa-equal-stiffness
description: KUKA LBR iiwa (bullet3 URDF) with equal joint stiffness, for trying the design rule
joints: [lbr_iiwa_joint_1, lbr_iiwa_joint_2, lbr_iiwa_joint_3, lbr_iiwa_joint_4, lbr_iiwa_joint_5, lbr_iiwa_joint_6, lbr_iiwa_joint_7]
groups:
  - joints: [lbr_iiwa_joint_1]
    stiffness: 5000.0
    damping: 5.0
  - joints: [lbr_iiwa_joint_2]
    stiffness: 5000.0
    damping: 5.0
  - joints: [lbr_iiwa_joint_3]
    stiffness: 5000.0
    damping: 5.0
  - joints: [lbr_iiwa_joint_4]
    stiffness: 5000.0
    damping: 5.0
  - joints: [lbr_iiwa_joint_5]
    stiffness: 5000.0
    damping: 5.0
  - joints: [lbr_iiwa_joint_6]
    stiffness: 5000.0
    damping: 5.0
  - joints: [lbr_iiwa_joint_7]
    stiffness: 5000.0
    damping: 5.0
motors:
  inertia: [0.4, 0.4, 0.2, 0.2, 0.2, 0.05, 0.05]
  torque_limit: [176.0, 176.0, 110.0, 110.0, 12.0, 12.0, 12.0]
rigid_body:
  kind: urdf
  path: model.urdf
