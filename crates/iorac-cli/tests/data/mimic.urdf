<?xml version="1.0"?>
<!-- Test arm for the URDF importer: a 3-joint arm whose elbow mimics the shoulder (not
     supported), with a
     fixed tool on link2. Joints are listed out of tree order on purpose; the wrist joint
     comes before the tool_mount joint, so link3 precedes the tool body. -->
<robot name="arm3">
  <link name="base"/>

  <link name="link1">
    <inertial>
      <origin xyz="0.02 -0.01 0.15" rpy="0.1 0.0 -0.2"/>
      <mass value="2.5"/>
      <inertia ixx="0.031" ixy="0.001" ixz="-0.002" iyy="0.029" iyz="0.0005" izz="0.012"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.05" length="0.3"/></geometry>
    </visual>
  </link>

  <link name="link2">
    <inertial>
      <origin xyz="0.2 0.01 -0.02" rpy="0.3 -0.4 0.5"/>
      <mass value="1.7"/>
      <inertia ixx="0.004" ixy="0.0002" ixz="0.0001" iyy="0.021" iyz="-0.0003" izz="0.02"/>
    </inertial>
  </link>

  <link name="tool">
    <inertial>
      <origin xyz="0.03 0 0.01" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0005"/>
    </inertial>
  </link>

  <link name="link3">
    <inertial>
      <origin xyz="0.12 -0.02 0.005" rpy="-0.2 0.15 1.1"/>
      <mass value="0.9"/>
      <inertia ixx="0.0011" ixy="-0.0001" ixz="0.00005" iyy="0.006" iyz="0.0002" izz="0.0062"/>
    </inertial>
  </link>

  <joint name="wrist" type="revolute">
    <origin xyz="0.3 0.05 0.0" rpy="0.3 -0.2 0.5"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="3"/>
    <dynamics damping="0.05" friction="0.0"/>
  </joint>

  <joint name="shoulder" type="revolute">
    <origin xyz="0 0 0.3" rpy="0 0 0.4"/>
    <parent link="base"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="40" velocity="2"/>
    <dynamics damping="0.1"/>
  </joint>

  <joint name="tool_mount" type="fixed">
    <origin xyz="0.25 0 0.04" rpy="0.1 0.2 0.3"/>
    <parent link="link2"/>
    <child link="tool"/>
  </joint>

  <joint name="elbow" type="revolute">
    <origin xyz="0.05 0 0.3" rpy="1.5707963267948966 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 1 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
    <mimic joint="shoulder" multiplier="0.5"/>
  </joint>
</robot>
