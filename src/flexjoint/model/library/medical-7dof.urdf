<?xml version="1.0"?>
<!-- medical-7dof: a documented stand-in for the DLR medical robot (geometry and masses are not published).
     Seven revolute joints, pitch/roll pairs 2-3, 4-5, 6-7 (coupled by differential gears in the model file),
     about 10 kg of moving mass. Links are solid cylinders along their z axis; the pitch joints turn about y.
     Sized so that joint 4 carries at most about 18 N m of gravity (Table I of Le Tien et al. 2007) and
     M_44 is about 0.7 kg m^2 with the forearm stretched. See docs/medical-7dof.md. -->
<robot name="medical-7dof">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.00677333" ixy="0" ixz="0" iyy="0.00677333" iyz="0" izz="0.00288"/>
    </inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="100" velocity="3"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0004625" ixy="0" ixz="0" iyy="0.0004625" iyz="0" izz="0.000625"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="100" velocity="3"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="2.2"/>
      <inertia ixx="0.0307083" ixy="0" ixz="0" iyy="0.0307083" iyz="0" izz="0.00275"/>
    </inertial>
  </link>
  <joint name="j3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="100" velocity="3"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000285833" ixy="0" ixz="0" iyy="0.000285833" iyz="0" izz="0.000405"/>
    </inertial>
  </link>
  <joint name="j4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="100" velocity="3"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <mass value="3.2"/>
      <inertia ixx="0.03618" ixy="0" ixz="0" iyy="0.03618" iyz="0" izz="0.00324"/>
    </inertial>
  </link>
  <joint name="j5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="100" velocity="3"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000304167" ixy="0" ixz="0" iyy="0.000304167" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <joint name="j6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.36" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="100" velocity="3"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0 0 0.16" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.00222" ixy="0" ixz="0" iyy="0.00222" iyz="0" izz="0.00144"/>
    </inertial>
  </link>
  <joint name="j7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="100" velocity="3"/>
  </joint>
</robot>
