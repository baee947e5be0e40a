<?xml version="1.0"?>
<robot name="octo_coaxial_dual_arm">
<!--
  A coaxial octocopter (X8) with two 2-joint arms: four booms at 45, 135, 225 and 315
  degrees, 0.30 m from the centre, each carrying two rotors on one axis, one 45 mm above
  the boom and one 45 mm below it, both thrusting up (+Z) and spinning opposite ways. The
  upper rotors alternate ccw/cw around the booms, the lower ones cw/ccw, so that every boom's
  pair cancels its own reaction torque at equal thrust. Its allocation matrix has rank 4
  (thrust and three moments), with each boom's pair acting on the same line: the pairs are
  redundant, which the least-thrust trim and the prioritised allocation resolve.
  The airframe is illustrative (a 2.5 kg X8 of the size research groups fly; rotor limit
  8 N, yaw-moment coefficient 0.016 m as in RotorS' firefly), not a published one.
  Arms: a left and a right arm, each a shoulder and an elbow pitching about +Y, hung 0.12 m
  below the base origin at y = +-0.12 m (under the ends of a spreader bar 85 mm below the
  origin); each link a 0.15 kg tube of 0.18 m.
  Rotor numbering: rotors 1-4 the upper ones, boom by boom counter-clockwise from +X+Y;
  rotors 5-8 the lower ones in the same boom order.
-->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.045" ixy="0" ixz="0" iyy="0.045" iyz="0" izz="0.080"/>
    </inertial>
    <visual name="hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.14 0.14 0.06"/></geometry>
      <material name="hub"><color rgba="0.2 0.2 0.25 1"/></material>
    </visual>
    <visual name="spreader">
      <origin xyz="0 0 -0.085" rpy="0 0 0"/>
      <geometry><box size="0.03 0.26 0.02"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="boom_1">
      <origin xyz="0.10607 0.10607 0" rpy="0 0 0.785398"/>
      <geometry><box size="0.3 0.02 0.015"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="boom_2">
      <origin xyz="-0.10607 0.10607 0" rpy="0 0 2.356194"/>
      <geometry><box size="0.3 0.02 0.015"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="boom_3">
      <origin xyz="-0.10607 -0.10607 0" rpy="0 0 3.926991"/>
      <geometry><box size="0.3 0.02 0.015"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="boom_4">
      <origin xyz="0.10607 -0.10607 0" rpy="0 0 5.497787"/>
      <geometry><box size="0.3 0.02 0.015"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <collision name="hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.14 0.14 0.06"/></geometry>
    </collision>
    <collision name="spreader">
      <origin xyz="0 0 -0.085" rpy="0 0 0"/>
      <geometry><box size="0.03 0.26 0.02"/></geometry>
    </collision>
    <collision name="rotor_1_disk">
      <origin xyz="0.21213 0.21213 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_2_disk">
      <origin xyz="-0.21213 0.21213 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_3_disk">
      <origin xyz="-0.21213 -0.21213 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_4_disk">
      <origin xyz="0.21213 -0.21213 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_5_disk">
      <origin xyz="0.21213 0.21213 -0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_6_disk">
      <origin xyz="-0.21213 0.21213 -0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_7_disk">
      <origin xyz="-0.21213 -0.21213 -0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_8_disk">
      <origin xyz="0.21213 -0.21213 -0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.01"/></geometry>
    </collision>
  </link>

  <link name="left_link_1">
    <inertial>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="4.11150e-04" ixy="0" ixz="0" iyy="4.11150e-04" iyz="0" izz="1.23000e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.18"/></geometry>
      <material name="arm"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.18"/></geometry>
    </collision>
  </link>
  <link name="left_link_2">
    <inertial>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="4.11150e-04" ixy="0" ixz="0" iyy="4.11150e-04" iyz="0" izz="1.23000e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.18"/></geometry>
      <material name="arm"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.18"/></geometry>
    </collision>
  </link>
  <link name="right_link_1">
    <inertial>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="4.11150e-04" ixy="0" ixz="0" iyy="4.11150e-04" iyz="0" izz="1.23000e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.18"/></geometry>
      <material name="arm"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.18"/></geometry>
    </collision>
  </link>
  <link name="right_link_2">
    <inertial>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="4.11150e-04" ixy="0" ixz="0" iyy="4.11150e-04" iyz="0" izz="1.23000e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.18"/></geometry>
      <material name="arm"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0900" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.18"/></geometry>
    </collision>
  </link>
  <!-- The left arm: its shoulder 0.12 m below the base origin at y = +0.12 m. -->
  <joint name="left_shoulder" type="revolute">
    <origin xyz="0 0.12 -0.12" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="left_link_1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="3" velocity="10"/>
  </joint>
  <joint name="left_elbow" type="revolute">
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
    <parent link="left_link_1"/>
    <child link="left_link_2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="3" velocity="10"/>
  </joint>
  <!-- The right arm: its shoulder 0.12 m below the base origin at y = -0.12 m. -->
  <joint name="right_shoulder" type="revolute">
    <origin xyz="0 -0.12 -0.12" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="right_link_1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="3" velocity="10"/>
  </joint>
  <joint name="right_elbow" type="revolute">
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
    <parent link="right_link_1"/>
    <child link="right_link_2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="3" velocity="10"/>
  </joint>

  <!-- muav-validate extension: the eight rotors. -->
  <muav_rotor name="rotor_1" link="base_link" index="1" spin="ccw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="8" radius="0.12">
    <origin xyz="0.21213 0.21213 0.045" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_2" link="base_link" index="2" spin="cw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="8" radius="0.12">
    <origin xyz="-0.21213 0.21213 0.045" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_3" link="base_link" index="3" spin="ccw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="8" radius="0.12">
    <origin xyz="-0.21213 -0.21213 0.045" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_4" link="base_link" index="4" spin="cw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="8" radius="0.12">
    <origin xyz="0.21213 -0.21213 0.045" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_5" link="base_link" index="5" spin="cw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="8" radius="0.12">
    <origin xyz="0.21213 0.21213 -0.045" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_6" link="base_link" index="6" spin="ccw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="8" radius="0.12">
    <origin xyz="-0.21213 0.21213 -0.045" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_7" link="base_link" index="7" spin="cw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="8" radius="0.12">
    <origin xyz="-0.21213 -0.21213 -0.045" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_8" link="base_link" index="8" spin="ccw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="8" radius="0.12">
    <origin xyz="0.21213 -0.21213 -0.045" rpy="0 0 0"/>
  </muav_rotor>
</robot>
