# A three-joint arm whose joints turn +-2 pi, for the tests: no torque limit here, so the URDF's efforts
# are the motors' limits; its velocity limits bound the built-in scenarios' default moves.
name: wide-arm
description: 3-joint arm with joints of +-2 pi (torque limits from the URDF's effort)
joints: [pan, lift, elbow]
groups:
  - {joints: [pan], stiffness: 8000.0, damping: 8.0}
  - {joints: [lift], stiffness: 8000.0, damping: 8.0}
  - {joints: [elbow], stiffness: 3000.0, damping: 3.0}
motors:
  inertia: [0.4, 0.4, 0.1]
rigid_body:
  kind: urdf
  path: arm.urdf
