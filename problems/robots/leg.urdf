<?xml version="1.0"?>
<!-- A two-joint leg (hip, knee) swinging in the sagittal x-z plane, hanging along -z at q = 0, gravity
     -z. Thigh 0.30 m, 1.2 kg, centre of mass 0.13 m below the hip; shank with foot 0.30 m, 0.8 kg, centre
     of mass 0.17 m below the knee. Inertias of slender rods about the centre of mass (m L^2 / 12).
     Illustrative values of a small legged robot (not a measured robot). The hip turns about +y (flexion
     positive, forward), the knee about -y (flexion positive, the shank backwards). The trunk holds the hip. -->
<robot name="leg">
  <link name="trunk"/>
  <link name="thigh">
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.009" ixy="0" ixz="0" iyy="0.009" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <link name="shank">
    <inertial>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="hip" type="revolute">
    <parent link="trunk"/>
    <child link="thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="100"/>
  </joint>
  <joint name="knee" type="revolute">
    <parent link="thigh"/>
    <child link="shank"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="100"/>
  </joint>
</robot>
