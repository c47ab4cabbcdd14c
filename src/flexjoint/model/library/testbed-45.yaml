# The coupled joint 4-5 test-bed of the DLR medical robot ([LeTien2007], Table I).
#
# Table I lists only the diagonal (SISO) values, in link coordinates:
#   J = 0.2984, 0.2984 kg m^2   M = 0.6807, 0.0057 kg m^2   max g = 18.076, 0 N m
#   k = 2976, 2815 N m/rad      d = 3.89, 1.0 N m s/rad
#   f_c = 4.4459, 3.3386 N m    f_v = 3.8197, 3.1624 N m s/rad
# The diagonals below are exactly those. The off-diagonal coupling is modelled here
# (it is not published); docs/testbed-45.md gives the full derivation.
#
# Stiffness. Each motor drives its input bevel gear through its own harmonic drive
# and shaft: a spring per motor, diagonal in motor coordinates, K_m = diag(c1, c2).
# Through the differential (T of eq. 3) its compliance in link coordinates is
# T K_m^-1 T^T, which couples the joints as soon as c1 != c2. The two drive trains of
# a pair differ: the motors are stacked on the axis, so motor 1 reaches the gear
# through a short hollow shaft and motor 2 through a long one; we take c1 = 2 c2.
# In series with it is the elasticity of the two output shafts (carrier of joint 4,
# output gear of joint 5), diagonal in link coordinates, K_g = diag(g4, g5), g4 = 2 g5.
# K = (T K_m^-1 T^T + K_g^-1)^-1 with c1 = 2146.2, c2 = 1073.1, g4 = 47172.7,
# g5 = 23586.4 N m/rad reproduces Table I's diagonal and gives k45 = -884.7 N m/rad,
# a coupling ratio k45 / sqrt(k44 k55) = -0.31.
#
# Damping. Harmonic drives dissipate in proportion to their stiffness (d_i = eta c_i,
# so d1 = 2 d2), mapped through T like the stiffness; the output bearings and seals
# add a diagonal part in link coordinates. With d1 = 0.6, d2 = 0.3 N m s/rad (motor
# coordinates) and 2.99, 0.1 N m s/rad at the outputs, D has Table I's diagonal and
# d45 = d2 - d1 = -0.3. D is far from proportional to K (d/k differs by a factor 3.7
# between the joints), as on the real test-bed.
#
# Link inertia. Joints 4 and 5 have parallel axes in the test-bed's plane; link 5 is
# balanced (Table I: max g = 0), so M_45 = I_5 = M_55 (planar two-link arm with the
# centre of mass of link 5 on its axis).
#
# Motors. J = T^-T J_m T^-1 = 2 j_m I for two equal motors, so j_m = 0.2984 / 2. The
# torque constant (after the gear) and the limit are not published: typical values
# for the motor class (assumed). Friction acts on the motors (eq. 14); for two equal
# motors both joints see f_c1 + f_c2 and f_v1 + f_v2 in link coordinates, so each
# motor gets half the mean of Table I's two joints.
name: testbed-45
description: Coupled joint 4-5 test-bed of the DLR medical robot (Le Tien et al. 2007, Table I)
joints: [j4, j5]
groups:
  - joints: [j4, j5]
    coupling: differential
    stiffness: [[2976.0, -884.7], [-884.7, 2815.0]]
    damping: [[3.89, -0.3], [-0.3, 1.0]]
motors:
  inertia: [0.1492, 0.1492]
  torque_constant: [5.0, 5.0]
  torque_limit: [40.0, 40.0]
  friction: {coulomb: [1.9461, 1.9461], viscous: [1.7455, 1.7455], load: [0.0, 0.0], stick_velocity: 1.0e-3}
rigid_body:
  kind: constant
  mass_matrix: [[0.6807, 0.0057], [0.0057, 0.0057]]
  gravity_amplitude: [18.076, 0.0]
