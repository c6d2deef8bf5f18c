<?xml version="1.0"?>
<!--
  A two-joint arm whose links are drawn by meshes of its own (meshes/: an ASCII STL box in
  metres, a Wavefront OBJ wedge in millimetres) and primitives, for the replay's browser test
  (crates/iorac-view/tests/browser.rs): a base plate on the world, a column fixed to it
  (merged into the world), a shoulder about z, an elbow about y and a tool fixed to the
  forearm (merged into it) that reuses the STL at a fifth of its size.
-->
<robot name="mesh_arm">
  <material name="steel"><color rgba="0.55 0.6 0.68 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.15 1"/></material>

  <link name="world">
    <visual>
      <origin xyz="0 0 0.01"/>
      <geometry><box size="0.4 0.4 0.02"/></geometry>
      <material name="steel"/>
    </visual>
  </link>

  <link name="column">
    <visual>
      <origin xyz="0 0 -0.2" rpy="0 0 0.3"/>
      <geometry><cylinder radius="0.04" length="0.4"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <joint name="column_mount" type="fixed">
    <origin xyz="0 0 0.42"/>
    <parent link="world"/>
    <child link="column"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.15 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00072" ixy="0" ixz="0" iyy="0.00936" iyz="0" izz="0.00936"/>
    </inertial>
    <visual>
      <origin xyz="0.01 0 0.02" rpy="0.2 0 0"/>
      <geometry><mesh filename="meshes/upper_arm.stl"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <joint name="shoulder" type="revolute">
    <origin xyz="0 0 0.05"/>
    <parent link="column"/>
    <child link="upper_arm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/>
    <dynamics damping="0.05"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.12 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0045" iyz="0" izz="0.0045"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0.1"/>
      <geometry><mesh filename="package://mesh_arm/meshes/forearm.obj" scale="0.001 0.001 0.001"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="elbow" type="revolute">
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="5"/>
    <dynamics damping="0.05"/>
  </joint>

  <link name="tool">
    <inertial>
      <mass value="0.2"/>
      <inertia ixx="0.000072" ixy="0" ixz="0" iyy="0.000072" iyz="0" izz="0.000072"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry><mesh filename="meshes/upper_arm.stl" scale="0.2 0.5 0.5"/></geometry>
    </visual>
  </link>
  <joint name="tool_mount" type="fixed">
    <origin xyz="0.25 0 0" rpy="0 0.4 0"/>
    <parent link="forearm"/>
    <child link="tool"/>
  </joint>
</robot>
