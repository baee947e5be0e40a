<?xml version="1.0"?>
<!--
  The paper's 4.34 kg quadcopter (urdf/muav.urdf: the same base, rotors and limits) with a
  slider arm: a carriage runs on a rail under the hub along the body's X axis (a prismatic
  joint, -0.15 to +0.15 m, 20 N, 0.5 m/s), 70 mm below the base origin, and carries a
  pitching link (a 0.2 kg tube of 0.2 m about +Y). Sliding the carriage moves the vehicle's
  centre of mass along X, as the moving-battery and linear-rail aerial manipulators do.
  Prismatic q is a length (m), its input a force (N).
-->
<robot name="muav_slider">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.34"/>
      <inertia ixx="0.0820" ixy="0" ixz="0" iyy="0.0845" iyz="0" izz="0.1377"/>
    </inertial>
    <visual name="hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.16 0.16 0.06"/></geometry>
      <material name="hull"><color rgba="0.25 0.25 0.3 1"/></material>
    </visual>
    <visual name="boom_x">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.66 0.03 0.02"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="boom_y">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.66 0.02"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="rail">
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <geometry><box size="0.44 0.02 0.02"/></geometry>
      <material name="rail"><color rgba="0.6 0.6 0.65 1"/></material>
    </visual>
    <collision name="hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.16 0.16 0.06"/></geometry>
    </collision>
    <collision name="rotor_1_disk">
      <origin xyz="0.33 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_2_disk">
      <origin xyz="0 -0.33 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_3_disk">
      <origin xyz="-0.33 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_4_disk">
      <origin xyz="0 0.33 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
  </link>

  <link name="carriage">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1.2e-4" ixy="0" ixz="0" iyy="1.2e-4" iyz="0" izz="1.6e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.06 0.06 0.04"/></geometry>
      <material name="carriage"><color rgba="0.2 0.6 0.9 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.06 0.06 0.04"/></geometry>
    </collision>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 -0.1000" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="6.74867e-04" ixy="0" ixz="0" iyy="6.74867e-04" iyz="0" izz="1.64000e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1000" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.2"/></geometry>
      <material name="arm"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1000" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="slide" type="prismatic">
    <origin xyz="0 0 -0.07" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="carriage"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.15" upper="0.15" effort="20" velocity="0.5"/>
  </joint>
  <joint name="wrist" type="revolute">
    <origin xyz="0 0 -0.04" rpy="0 0 0"/>
    <parent link="carriage"/>
    <child link="link_1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="5.0" velocity="10.0"/>
  </joint>

  <muav_rotor name="rotor_1" link="base_link" index="1" spin="ccw" yaw_moment_coefficient="8.004e-4" thrust_min="0" thrust_max="25" radius="0.12">
    <origin xyz="0.33 0 0.03" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_2" link="base_link" index="2" spin="cw" yaw_moment_coefficient="8.004e-4" thrust_min="0" thrust_max="25" radius="0.12">
    <origin xyz="0 -0.33 0.03" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_3" link="base_link" index="3" spin="ccw" yaw_moment_coefficient="8.004e-4" thrust_min="0" thrust_max="25" radius="0.12">
    <origin xyz="-0.33 0 0.03" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_4" link="base_link" index="4" spin="cw" yaw_moment_coefficient="8.004e-4" thrust_min="0" thrust_max="25" radius="0.12">
    <origin xyz="0 0.33 0.03" rpy="0 0 0"/>
  </muav_rotor>
</robot>
