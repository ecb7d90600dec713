<?xml version="1.0"?>
<!-- pehlivan2013: RiceWrist reduced to the wrist flexion/extension DOF (x4).
     The paper validates a reduced model of the parallel mechanism for this
     single-axis motion (eq. 11); we model that axis alone: a handle link
     rotating about a vertical axis, i.e. flexion/extension in the horizontal
     plane with the forearm in neutral (thumb up, the RiceWrist's vertical
     handle grip), so gravity does not load the motion: the 1 kg relaxed
     hand is inertia. (A pronated forearm would put gravity on the axis; the
     README reports what that does to the PD comparison.)
     Zero: hand in line with the forearm. Positive: flexion (axis 0 0 1).
     The 1 kg relaxed-hand load of the paper is NOT in this file: the plant
     adds it as a payload (plant parameter payload_kg, default of the
     pehlivan2013 node set 1.0 at frame "hand_load", 0.07 m from the axis),
     so the controller's nominal model does not know it. -->
<robot name="pehlivan2013_wrist">
  <link name="base_link"/>
  <link name="handle">
    <!-- handle and its gimbal: 0.4 kg, COM 0.03 m out, I about COM 6e-4 kg m^2 -->
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0006" iyz="0" izz="0.0006"/>
    </inertial>
  </link>
  <joint name="wrist_flexion" type="revolute">
    <parent link="base_link"/>
    <child link="handle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- RiceWrist flexion/extension range ±70 deg; velocity ceiling 111 deg/s
         is the reference's (pehlivan2013 Fig. 3), the motor allows more. -->
    <limit lower="-1.2217" upper="1.2217" effort="5.0" velocity="6.0"/>
  </joint>
  <link name="hand_load"/>
  <joint name="hand_load_joint" type="fixed">
    <parent link="handle"/>
    <child link="hand_load"/>
    <origin xyz="0.07 0 0" rpy="0 0 0"/>
  </joint>
</robot>
