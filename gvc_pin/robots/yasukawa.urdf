<?xml version="1.0"?>
<!--
  3-DOF "Yasukawa-like" arm of Herman's "Sliding mode control of rigid manipulators using
  generalized velocity components", Section 4 (parameters from Franelak 2002).

  Reading (see robots/README.md):
    * modified (Craig) DH: alpha0 = 0, alpha1 = -90 deg, alpha2 = 0; a2 = l1 = 0.4318 m; every d = 0;
      each joint rotates about its own frame's z axis;
    * the inertial origin of link k is its centre of mass p_k in frame k, with frame k's axes (rpy = 0);
    * ixx = J_xx, iyy = J_yy, izz = J_zz (central moments), ixy = -J_xy, ixz = -J_xz, iyz = -J_yz
      (the paper's J_xy... are products of inertia, integral of x y dm).
  Visual shapes and the massless "tool" frame are for display only: they carry no mass.
-->
<robot name="yasukawa">
  <material name="pedestal"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link1"><color rgba="0.85 0.55 0.15 1"/></material>
  <material name="link2"><color rgba="0.20 0.45 0.80 1"/></material>
  <material name="link3"><color rgba="0.25 0.70 0.35 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.35" rpy="0 0 0"/>
      <geometry><cylinder radius="0.10" length="0.50"/></geometry>
      <material name="pedestal"/>
    </visual>
  </link>

  <!-- joint 1: alpha0 = 0, a0 = 0, d1 = 0 -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>

  <link name="link1">
    <!-- m1 = 6.04 kg; p_y1 = 0.143 m, p_z1 = 0.014 m -->
    <inertial>
      <origin xyz="0 0.143 0.014" rpy="0 0 0"/>
      <mass value="6.04"/>
      <!-- J_xx1 = 0.317, J_yy1 = 0.0169, J_zz1 = 0.266, J_xy1 = 0, J_xz1 = 0, J_yz1 = -0.012 -->
      <inertia ixx="0.317" ixy="0" ixz="0" iyy="0.0169" iyz="0.012" izz="0.266"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.10"/></geometry>
      <material name="link1"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.07" length="0.20"/></geometry>
      <material name="link1"/>
    </visual>
  </link>

  <!-- joint 2: alpha1 = -90 deg, a1 = 0, d2 = 0 -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>

  <link name="link2">
    <!-- m2 = 17.4 kg; p_x2 = 0.068 m, p_y2 = 0.006 m -->
    <inertial>
      <origin xyz="0.068 0.006 0" rpy="0 0 0"/>
      <mass value="17.4"/>
      <!-- J_xx2 = 0.14, J_yy2 = 0.609, J_zz2 = 0.626, J_xy2 = 0.007, J_xz2 = -0.019, J_yz2 = -0.0017 -->
      <inertia ixx="0.14" ixy="-0.007" ixz="0.019" iyy="0.609" iyz="0.0017" izz="0.626"/>
    </inertial>
    <visual>
      <origin xyz="0.2159 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><box size="0.10 0.10 0.4318"/></geometry>
      <material name="link2"/>
    </visual>
  </link>

  <!-- joint 3: alpha2 = 0, a2 = l1 = 0.4318 m, d3 = 0 -->
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>

  <link name="link3">
    <!-- m3 = 35 kg; p_y3 = 0.3078 m -->
    <inertial>
      <origin xyz="0 0.3078 0" rpy="0 0 0"/>
      <mass value="35"/>
      <!-- J_xx3 = 0.862, J_yy3 = 0.002, J_zz3 = 0.35, J_xy3 = 0.002, J_xz3 = 0.001, J_yz3 = 0.002 -->
      <inertia ixx="0.862" ixy="-0.002" ixz="-0.001" iyy="0.002" iyz="-0.002" izz="0.35"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.14"/></geometry>
      <material name="link3"/>
    </visual>
    <visual>
      <origin xyz="0 0.3078 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.6156"/></geometry>
      <material name="link3"/>
    </visual>
  </link>

  <!-- display-only tool frame at the far end of link 3 (twice the centre of mass distance) -->
  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0 0.6156 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
