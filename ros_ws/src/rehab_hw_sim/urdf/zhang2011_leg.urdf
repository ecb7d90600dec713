<?xml version="1.0"?>
<!--
  zhang2011 two-link lower limb (docs/papers.md, "zhang2011"): two uniform rods in a
  vertical plane, thigh m1 = 15.2 kg, a1 = 0.42 m; crus m2 = 12.51 kg, a2 = 0.41 m.

  World plane: x horizontal (forward), z up; gravity (0, 0, -9.81).
  Each rod lies along its link's +x axis, COM at mid-length, inertia of a
  uniform rod about the COM: Iyy = Izz = m a^2 / 12 (Ixx = 1e-6 m a^2, a
  negligible placeholder). The joints rotate about y, so Iyy is the term that
  enters the dynamics; with these values the Pinocchio model reproduces the
  paper's M0, V0 and G0 to round-off.

  Zero and positive direction:
    hip_flexion  q1: 0 = thigh horizontal, pointing forward (+x); axis 0 -1 0,
                     so q1 > 0 lifts the knee toward +z. Angle from the horizontal.
    knee_flexion q2: relative to the thigh (the paper's M0 uses q2 relative);
                     0 = leg straight; axis 0 -1 0, so q2 < 0 flexes the knee
                     (the foot drops below the thigh line). Absolute crus angle
                     from the horizontal = q1 + q2.
  Foot (pedal / force-sensor point): (x, z) = (a1 cos q1 + a2 cos(q1+q2),
                                               a1 sin q1 + a2 sin(q1+q2)).
-->
<robot name="zhang2011_leg">

  <link name="base_link"/>

  <link name="thigh">
    <inertial>
      <origin xyz="0.21 0 0" rpy="0 0 0"/>
      <mass value="15.2"/>
      <!-- m a1^2 / 12 = 15.2 * 0.42^2 / 12 = 0.22344 -->
      <inertia ixx="2.68128e-6" ixy="0" ixz="0" iyy="0.22344" iyz="0" izz="0.22344"/>
    </inertial>
    <visual>
      <origin xyz="0.21 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.42"/></geometry>
    </visual>
  </link>

  <link name="crus">
    <inertial>
      <origin xyz="0.205 0 0" rpy="0 0 0"/>
      <mass value="12.51"/>
      <!-- m a2^2 / 12 = 12.51 * 0.41^2 / 12 = 0.17524425 -->
      <inertia ixx="2.102931e-6" ixy="0" ixz="0" iyy="0.17524425" iyz="0" izz="0.17524425"/>
    </inertial>
    <visual>
      <origin xyz="0.205 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.41"/></geometry>
    </visual>
  </link>

  <!-- Massless foot pedal / force sensor point at the distal end of the crus. -->
  <link name="foot"/>

  <joint name="hip_flexion" type="revolute">
    <parent link="base_link"/>
    <child link="thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.571" upper="1.571" effort="200" velocity="3.0"/>
  </joint>

  <joint name="knee_flexion" type="revolute">
    <parent link="thigh"/>
    <child link="crus"/>
    <origin xyz="0.42 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.618" upper="0.0" effort="200" velocity="3.0"/>
  </joint>

  <joint name="foot_fixed" type="fixed">
    <parent link="crus"/>
    <child link="foot"/>
    <origin xyz="0.41 0 0" rpy="0 0 0"/>
  </joint>

</robot>
