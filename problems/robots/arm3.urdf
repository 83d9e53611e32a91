<?xml version="1.0"?>
<!-- A three-joint planar arm (shoulder, elbow, wrist) in the vertical x-z plane, all axes along -y so
     that positive angles lift the arm; at q = 0 it is stretched out horizontally along +x, gravity -z.
     Upper arm 0.30 m, 1.5 kg; forearm 0.25 m, 1.0 kg; hand 0.15 m, 0.5 kg (centres of mass at mid-length,
     slender-rod inertias m L^2 / 12). Illustrative values, like the RRR arm of the elastic-actuation-arm
     study, not a measured robot. -->
<robot name="arm3">
  <link name="base"/>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.01125" iyz="0" izz="0.01125"/>
    </inertial>
  </link>
  <link name="forearm">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0052083333333333" iyz="0" izz="0.0052083333333333"/>
    </inertial>
  </link>
  <link name="hand">
    <inertial>
      <origin xyz="0.075 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0009375" iyz="0" izz="0.0009375"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="100"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="100"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="100"/>
  </joint>
</robot>
