<?xml version="1.0"?>
<!-- A UR5-like arm in the layout of ROS-Industrial descriptions: world, base_link and
     base_link_inertia, six revolute joints, flange and tool0 on fixed joints, a base frame.
     Masses and lengths of the published UR5 kinematics (d1 0.089159, a2 0.425, a3 0.39225,
     d4 0.10915, d5 0.09465, d6 0.0823); inertias of solid cylinders. Used by the benchmark of
     fixed-link merging. -->
<robot name="ur5_like">
  <link name="world"/>
  <link name="base_link"/>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <link name="base_link_inertia"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="4.0"/><inertia ixx="0.00443333" ixy="0" ixz="0" iyy="0.00443333" iyz="0" izz="0.0072"/></inertial></link>
  <joint name="base_link-base_link_inertia" type="fixed"><parent link="base_link"/><child link="base_link_inertia"/><origin xyz="0 0 0" rpy="0 0 3.141592653589793"/></joint>
  <link name="shoulder_link"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="3.7"/><inertia ixx="0.0102675" ixy="0" ixz="0" iyy="0.0102675" iyz="0" izz="0.00666"/></inertial></link>
  <joint name="shoulder_pan_joint" type="revolute"><parent link="base_link_inertia"/><child link="shoulder_link"/><origin xyz="0 0 0.089159" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185" upper="6.283185" effort="150" velocity="3.15"/></joint>
  <link name="upper_arm_link"><inertial><origin xyz="-0.2125 0 0.136" rpy="0 1.5707963267948966 0"/><mass value="8.393"/><inertia ixx="0.226891" ixy="0" ixz="0" iyy="0.226891" iyz="0" izz="0.0151074"/></inertial></link>
  <joint name="shoulder_lift_joint" type="revolute"><parent link="shoulder_link"/><child link="upper_arm_link"/><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185" upper="6.283185" effort="150" velocity="3.15"/></joint>
  <link name="forearm_link"><inertial><origin xyz="-0.196125 0 0.0165" rpy="0 1.5707963267948966 0"/><mass value="2.275"/><inertia ixx="0.0494433" ixy="0" ixz="0" iyy="0.0494433" iyz="0" izz="0.004095"/></inertial></link>
  <joint name="elbow_joint" type="revolute"><parent link="upper_arm_link"/><child link="forearm_link"/><origin xyz="-0.425 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185" upper="6.283185" effort="150" velocity="3.15"/></joint>
  <link name="wrist_1_link"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.219"/><inertia ixx="0.0025599" ixy="0" ixz="0" iyy="0.0025599" iyz="0" izz="0.0021942"/></inertial></link>
  <joint name="wrist_1_joint" type="revolute"><parent link="forearm_link"/><child link="wrist_1_link"/><origin xyz="-0.39225 0 0.10915" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185" upper="6.283185" effort="28" velocity="3.2"/></joint>
  <link name="wrist_2_link"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.219"/><inertia ixx="0.0025599" ixy="0" ixz="0" iyy="0.0025599" iyz="0" izz="0.0021942"/></inertial></link>
  <joint name="wrist_2_joint" type="revolute"><parent link="wrist_1_link"/><child link="wrist_2_link"/><origin xyz="0 -0.09465 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185" upper="6.283185" effort="28" velocity="3.2"/></joint>
  <link name="wrist_3_link"><inertial><origin xyz="0 0 -0.01525" rpy="0 0 0"/><mass value="0.1879"/><inertia ixx="8.06248e-05" ixy="0" ixz="0" iyy="8.06248e-05" iyz="0" izz="0.000132117"/></inertial></link>
  <joint name="wrist_3_joint" type="revolute"><parent link="wrist_2_link"/><child link="wrist_3_link"/><origin xyz="0 0.0823 0" rpy="1.5707963267948966 3.141592653589793 3.141592653589793"/><axis xyz="0 0 1"/><limit lower="-6.283185" upper="6.283185" effort="28" velocity="3.2"/></joint>
  <link name="flange"/>
  <joint name="wrist_3-flange" type="fixed"><parent link="wrist_3_link"/><child link="flange"/><origin xyz="0 0 0" rpy="0 -1.5707963267948966 -1.5707963267948966"/></joint>
  <link name="tool0"/>
  <joint name="flange-tool0" type="fixed"><parent link="flange"/><child link="tool0"/><origin xyz="0 0 0" rpy="1.5707963267948966 0 1.5707963267948966"/></joint>
  <link name="ft_sensor"><inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="0.25"/><inertia ixx="0.000133333" ixy="0" ixz="0" iyy="0.000133333" iyz="0" izz="0.0002"/></inertial></link>
  <joint name="tool0-ft_sensor" type="fixed"><parent link="tool0"/><child link="ft_sensor"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <link name="base"/>
  <joint name="base_link-base_fixed_joint" type="fixed"><parent link="base_link"/><child link="base"/><origin xyz="0 0 0" rpy="0 0 3.141592653589793"/></joint>
</robot>
