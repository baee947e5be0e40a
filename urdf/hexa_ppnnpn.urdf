<?xml version="1.0"?>
<robot name="hexa_ppnnpn">
<!--
  The hexacopter of urdf/hexa_firefly.urdf (the AscTec Firefly airframe as RotorS describes
  it, with the same 3-joint arm; see that file for the sources and the Izz correction) with
  its spins in the PPNNPN layout instead of the alternating PNPNPN one: rotors 1 to 6 (at
  30, 90, 150, 210, 270 and 330 degrees) spin ccw, ccw, cw, cw, ccw, cw.
  Why: with the alternating layout, a hexacopter that loses any one rotor can no longer
  hold its yaw moment at hover within the others' limits (controllable only with yaw given
  up), while the PPNNPN layout stays fully controllable after losing rotor 1, 2, 3 or 4
  (Du, Quan, Yang and Cai, "Controllability analysis for multirotor helicopter rotor
  degradation and failure", J. Guidance, Control, and Dynamics, 2015). `inspect` shows both.
-->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0347563" ixy="0" ixz="0" iyy="0.0458929" iyz="0" izz="0.0806"/>
    </inertial>
    <visual name="hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.16"/></geometry>
      <material name="hub"><color rgba="0.2 0.2 0.25 1"/></material>
    </visual>
    <visual name="boom_1">
      <origin xyz="0.09310 0.05375 0.02" rpy="0 0 0.523599"/>
      <geometry><box size="0.215 0.02 0.01"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="boom_2">
      <origin xyz="0.00000 0.10750 0.02" rpy="0 0 1.570796"/>
      <geometry><box size="0.215 0.02 0.01"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="boom_3">
      <origin xyz="-0.09310 0.05375 0.02" rpy="0 0 2.617994"/>
      <geometry><box size="0.215 0.02 0.01"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="boom_4">
      <origin xyz="-0.09310 -0.05375 0.02" rpy="0 0 3.665191"/>
      <geometry><box size="0.215 0.02 0.01"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="boom_5">
      <origin xyz="-0.00000 -0.10750 0.02" rpy="0 0 4.712389"/>
      <geometry><box size="0.215 0.02 0.01"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <visual name="boom_6">
      <origin xyz="0.09310 -0.05375 0.02" rpy="0 0 5.759587"/>
      <geometry><box size="0.215 0.02 0.01"/></geometry>
      <material name="boom"><color rgba="0.4 0.4 0.45 1"/></material>
    </visual>
    <collision name="hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.16"/></geometry>
    </collision>
    <collision name="rotor_1_disk">
      <origin xyz="0.18620 0.10750 0.037" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_2_disk">
      <origin xyz="0.00000 0.21500 0.037" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_3_disk">
      <origin xyz="-0.18620 0.10750 0.037" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_4_disk">
      <origin xyz="-0.18620 -0.10750 0.037" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_5_disk">
      <origin xyz="-0.00000 -0.21500 0.037" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
    </collision>
    <collision name="rotor_6_disk">
      <origin xyz="0.18620 -0.10750 0.037" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
    </collision>
  </link>

  <link name="link_1">
    <inertial>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1.91600e-04" ixy="0" ixz="0" iyy="1.91600e-04" iyz="0" izz="8.2000e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.15"/></geometry>
      <material name="arm"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.15"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1.91600e-04" ixy="0" ixz="0" iyy="1.91600e-04" iyz="0" izz="8.2000e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.15"/></geometry>
      <material name="arm"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.15"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1.91600e-04" ixy="0" ixz="0" iyy="1.91600e-04" iyz="0" izz="8.2000e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.15"/></geometry>
      <material name="arm"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.15"/></geometry>
    </collision>
  </link>
  <!-- The shoulder sits 120 mm below the base origin, 40 mm under the hub. -->
  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 -0.12" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="2" velocity="10.0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <origin xyz="0 0 -0.15" rpy="0 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="2" velocity="10.0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <origin xyz="0 0 -0.15" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.6" upper="2.6" effort="2" velocity="10.0"/>
  </joint>

  <!-- muav-validate extension: the six rotors. -->
  <muav_rotor name="rotor_1" link="base_link" index="1" spin="ccw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="6.003" radius="0.1">
    <origin xyz="0.18620 0.10750 0.037" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_2" link="base_link" index="2" spin="ccw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="6.003" radius="0.1">
    <origin xyz="0.00000 0.21500 0.037" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_3" link="base_link" index="3" spin="cw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="6.003" radius="0.1">
    <origin xyz="-0.18620 0.10750 0.037" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_4" link="base_link" index="4" spin="cw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="6.003" radius="0.1">
    <origin xyz="-0.18620 -0.10750 0.037" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_5" link="base_link" index="5" spin="ccw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="6.003" radius="0.1">
    <origin xyz="-0.00000 -0.21500 0.037" rpy="0 0 0"/>
  </muav_rotor>
  <muav_rotor name="rotor_6" link="base_link" index="6" spin="cw" yaw_moment_coefficient="0.016" thrust_min="0" thrust_max="6.003" radius="0.1">
    <origin xyz="0.18620 -0.10750 0.037" rpy="0 0 0"/>
  </muav_rotor>
</robot>
