<?xml version="1.0" ?>
<!-- A 7-joint arm with a two-finger gripper, written for the tests of flexjoint: the kinematics and
     joint limits of a common research arm (joint 4 cannot reach 0), made-up inertials. -->
<robot name="gripper_arm">
  <link name="link0"/>
  <link name="link1"><inertial><origin xyz="0 -0.04 -0.05" rpy="0 0 0"/><mass value="2.7"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.006"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0 -0.07 0.04" rpy="0 0 0"/><mass value="2.7"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.02"/></inertial></link>
  <link name="link3"><inertial><origin xyz="0.04 0.02 -0.05" rpy="0 0 0"/><mass value="2.4"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.006"/></inertial></link>
  <link name="link4"><inertial><origin xyz="-0.04 0.05 0.02" rpy="0 0 0"/><mass value="2.4"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.01"/></inertial></link>
  <link name="link5"><inertial><origin xyz="0 0.04 -0.11" rpy="0 0 0"/><mass value="2.7"/><inertia ixx="0.025" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.006"/></inertial></link>
  <link name="link6"><inertial><origin xyz="0.05 -0.01 0.01" rpy="0 0 0"/><mass value="1.5"/><inertia ixx="0.003" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial></link>
  <link name="link7"><inertial><origin xyz="0 0 0.08" rpy="0 0 0"/><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0005"/></inertial></link>
  <link name="hand"><inertial><origin xyz="0 0 0.03" rpy="0 0 0"/><mass value="0.7"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.002"/></inertial></link>
  <link name="leftfinger"><inertial><origin xyz="0 0.01 0.02" rpy="0 0 0"/><mass value="0.015"/><inertia ixx="2e-06" ixy="0" ixz="0" iyy="2e-06" iyz="0" izz="1e-06"/></inertial></link>
  <link name="rightfinger"><inertial><origin xyz="0 -0.01 0.02" rpy="0 0 0"/><mass value="0.015"/><inertia ixx="2e-06" ixy="0" ixz="0" iyy="2e-06" iyz="0" izz="1e-06"/></inertial></link>
  <joint name="arm_joint1" type="revolute"><parent link="link0"/><child link="link1"/><origin rpy="0 0 0" xyz="0 0 0.333"/><axis xyz="0 0 1"/><limit effort="87" lower="-2.8973" upper="2.8973" velocity="2.0"/></joint>
  <joint name="arm_joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin rpy="-1.57079632679 0 0" xyz="0 0 0"/><axis xyz="0 0 1"/><limit effort="87" lower="-1.7628" upper="1.7628" velocity="2.0"/></joint>
  <joint name="arm_joint3" type="revolute"><parent link="link2"/><child link="link3"/><origin rpy="1.57079632679 0 0" xyz="0 -0.316 0"/><axis xyz="0 0 1"/><limit effort="87" lower="-2.8973" upper="2.8973" velocity="2.0"/></joint>
  <joint name="arm_joint4" type="revolute"><parent link="link3"/><child link="link4"/><origin rpy="1.57079632679 0 0" xyz="0.0825 0 0"/><axis xyz="0 0 1"/><limit effort="87" lower="-3.0718" upper="-0.0698" velocity="2.0"/></joint>
  <joint name="arm_joint5" type="revolute"><parent link="link4"/><child link="link5"/><origin rpy="-1.57079632679 0 0" xyz="-0.0825 0.384 0"/><axis xyz="0 0 1"/><limit effort="87" lower="-2.8973" upper="2.8973" velocity="2.0"/></joint>
  <joint name="arm_joint6" type="revolute"><parent link="link5"/><child link="link6"/><origin rpy="1.57079632679 0 0" xyz="0 0 0"/><axis xyz="0 0 1"/><limit effort="87" lower="-0.0175" upper="3.7525" velocity="2.0"/></joint>
  <joint name="arm_joint7" type="revolute"><parent link="link6"/><child link="link7"/><origin rpy="1.57079632679 0 0" xyz="0.088 0 0"/><axis xyz="0 0 1"/><limit effort="87" lower="-2.8973" upper="2.8973" velocity="2.0"/></joint>
  <joint name="hand_joint" type="fixed"><parent link="link7"/><child link="hand"/><origin rpy="0 0 -0.785398163397" xyz="0 0 0.107"/></joint>
  <joint name="finger_joint1" type="prismatic"><parent link="hand"/><child link="leftfinger"/><origin rpy="0 0 0" xyz="0 0 0.0584"/><axis xyz="0 1 0"/><limit effort="87" lower="0.0" upper="0.04" velocity="2.0"/></joint>
  <joint name="finger_joint2" type="prismatic"><parent link="hand"/><child link="rightfinger"/><origin rpy="0 0 0" xyz="0 0 0.0584"/><axis xyz="0 -1 0"/><limit effort="87" lower="0.0" upper="0.04" velocity="2.0"/></joint>
</robot>
