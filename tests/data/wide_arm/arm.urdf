<?xml version="1.0"?>
<!-- A three-joint arm for the tests whose joints turn +-2 pi, as many industrial arms do: the URDF's
     effort and velocity limits are the only limits of the model (its model file gives no torque limit).
     Made-up inertials of a small arm; the efforts and velocities of a common 5 kg arm. -->
<robot name="wide_arm">
  <link name="base"/>
  <link name="shoulder"><inertial><origin xyz="0 0 0.05"/><mass value="3.7"/><inertia ixx="0.0103" ixy="0" ixz="0" iyy="0.0103" iyz="0" izz="0.0067"/></inertial></link>
  <link name="upper_arm"><inertial><origin xyz="0.21 0 0"/><mass value="8.4"/><inertia ixx="0.0151" ixy="0" ixz="0" iyy="0.134" iyz="0" izz="0.134"/></inertial></link>
  <link name="forearm"><inertial><origin xyz="0.19 0 0"/><mass value="2.3"/><inertia ixx="0.0041" ixy="0" ixz="0" iyy="0.0312" iyz="0" izz="0.0312"/></inertial></link>
  <joint name="pan" type="revolute"><parent link="base"/><child link="shoulder"/><origin rpy="0 0 0" xyz="0 0 0.089"/><axis xyz="0 0 1"/><limit effort="150" lower="-6.283185307179586" upper="6.283185307179586" velocity="3.15"/></joint>
  <joint name="lift" type="revolute"><parent link="shoulder"/><child link="upper_arm"/><origin rpy="1.5707963267948966 0 0" xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit effort="150" lower="-6.283185307179586" upper="6.283185307179586" velocity="3.15"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper_arm"/><child link="forearm"/><origin rpy="0 0 0" xyz="0.425 0 0"/><axis xyz="0 0 1"/><limit effort="28" lower="-6.283185307179586" upper="6.283185307179586" velocity="3.2"/></joint>
</robot>
