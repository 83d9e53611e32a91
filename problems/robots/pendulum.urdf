<?xml version="1.0"?>
<!-- The pendulum bench of Beckerle et al. (problems/beckerle2017.toml) as a one-joint robot.
     Link: M = 1.85 kg at l = 0.241 m below the joint (Table I); its inertia about the centre of mass is
     I_com = J_l2 - M l^2 = 0.157 - 1.85 * 0.241^2 = 0.04955015 kg m^2, so that the link and output shaft
     together have J_l2 = 0.157 kg m^2 about the joint, as in the single-joint model.
     The joint turns about x; theta = 0 hangs down (gravity -z), where the single-joint model has
     its M g l sin(theta). -->
<robot name="pendulum">
  <link name="base"/>
  <link name="link">
    <inertial>
      <origin xyz="0 0 -0.241" rpy="0 0 0"/>
      <mass value="1.85"/>
      <inertia ixx="0.04955015" ixy="0" ixz="0" iyy="0.04955015" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="joint" type="revolute">
    <parent link="base"/>
    <child link="link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="100"/>
  </joint>
</robot>
