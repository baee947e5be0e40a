<?xml version="1.0"?>
<!-- Fixture: link_3 and link_4 are each the other's parent: a loop of joints beside the arm -->
<robot name="muav">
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

  <link name="link_1">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="6.7487e-4" ixy="0" ixz="0" iyy="6.7487e-4" iyz="0" izz="1.64e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.2"/></geometry>
      <material name="arm"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.2"/></geometry>
    </collision>
  </link>

  <link name="link_2">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="6.7487e-4" ixy="0" ixz="0" iyy="6.7487e-4" iyz="0" izz="1.64e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.2"/></geometry>
      <material name="arm"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.2"/></geometry>
    </collision>
  </link>

  <!-- The shoulder sits 50 mm below the base centre of mass. -->
  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="5.0" velocity="10.0"/>
  </joint>

  <joint name="joint_2" type="revolute">
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="5.0" velocity="10.0"/>
  </joint>

  <link name="link_3">
    <inertial>
      <origin xyz="0 0 -0.1"/>
      <mass value="0.2"/>
      <inertia ixx="6.7e-4" ixy="0" ixz="0" iyy="6.7e-4" iyz="0" izz="1.6e-5"/>
    </inertial>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0 -0.1"/>
      <mass value="0.2"/>
      <inertia ixx="6.7e-4" ixy="0" ixz="0" iyy="6.7e-4" iyz="0" izz="1.6e-5"/>
    </inertial>
  </link>
  <joint name="joint_a" type="revolute">
    <origin xyz="0.1 0 -0.05"/>
    <parent link="link_4"/>
    <child link="link_3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="joint_b" type="revolute">
    <origin xyz="0.1 0 -0.05"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <!-- muav-validate extension: the four rotors (see the conventions above). -->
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
