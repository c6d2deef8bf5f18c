<?xml version="1.0"?>
<!--
  A 7-DOF upper-limb rehabilitation exoskeleton (right arm), ROS style.

  Chain: shoulder abduction/adduction, flexion/extension, internal/external rotation; a
  prismatic upper-arm length adjustment; elbow flexion/extension; forearm
  pronation/supination; wrist flexion/extension. At q = 0 the arm hangs down (-z) beside
  the body, x points forward, y to the left (the exoskeleton sits on the right: -y).

  Fixed links: the exoskeleton's base on the world (a stand), the elbow motor on the upper-arm
  slider, an IMU on the upper arm, a force/torque sensor in the forearm (the wrist is mounted
  on it), and the massless tool and sensor frames tool0, upper_arm_cuff_frame,
  forearm_cuff_frame and hand_imu_frame (links without <inertial>).

  Inertias: solid or hollow primitives of the listed masses (box, cylinder, tube formulas
  about the centre of mass, principal axes along the link axes unless rotated), so every
  tensor satisfies the triangle inequality. Units: m, kg, kg m^2, rad, N m, N.
-->
<robot name="upper_limb_exo">
  <link name="world"/>

  <!-- back plate and shoulder actuator frame, bolted to a stand: 4.5 kg -->
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.05 0.1" rpy="0 0 0"/>
      <mass value="4.5"/>
      <inertia ixx="0.06135" ixy="0" ixz="0" iyy="0.09375" iyz="0" izz="0.0351"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.05 0.1"/>
      <geometry><box size="0.30 0.06 0.40"/></geometry>
    </visual>
  </link>
  <joint name="stand_mount" type="fixed">
    <origin xyz="0 0 1.1" rpy="0 0 0"/>
    <parent link="world"/>
    <child link="base_link"/>
  </joint>

  <!-- shoulder abduction motor and bracket: 1.35 kg cylinder r 0.055, h 0.11 along x -->
  <link name="shoulder_abduction_link">
    <inertial>
      <origin xyz="0.0 -0.03 0.0" rpy="0 1.5707963267948966 0"/>
      <mass value="1.35"/>
      <inertia ixx="0.00238219" ixy="0" ixz="0" iyy="0.00238219" iyz="0" izz="0.00204188"/>
    </inertial>
    <visual>
      <origin xyz="0.0 -0.03 0.0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.055" length="0.11"/></geometry>
    </visual>
  </link>
  <joint name="shoulder_abduction" type="revolute">
    <origin xyz="0 -0.18 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="shoulder_abduction_link"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.35" upper="2.6" effort="60" velocity="2.0"/>
    <dynamics damping="0.8" friction="0.3"/>
  </joint>

  <!-- shoulder flexion motor on its arc guide: 1.1 kg box 0.09 x 0.12 x 0.10 -->
  <link name="shoulder_flexion_link">
    <inertial>
      <origin xyz="0.01 -0.02 -0.03" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.00223667" ixy="0" ixz="0" iyy="0.00165917" iyz="0" izz="0.0020625"/>
    </inertial>
    <visual>
      <origin xyz="0.01 -0.02 -0.03"/>
      <geometry><box size="0.09 0.12 0.10"/></geometry>
    </visual>
  </link>
  <joint name="shoulder_flexion" type="revolute">
    <origin xyz="0 -0.06 0" rpy="0 0 0"/>
    <parent link="shoulder_abduction_link"/>
    <child link="shoulder_flexion_link"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.8" upper="2.9" effort="60" velocity="2.0"/>
    <dynamics damping="0.8" friction="0.3"/>
  </joint>

  <!-- upper-arm tube with cuff rail: 1.25 kg tube r 0.025 - 0.035, 0.22 long -->
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.11" rpy="0 0 0"/>
      <mass value="1.25"/>
      <inertia ixx="0.00561979" ixy="0" ixz="0" iyy="0.00561979" iyz="0" izz="0.00115625"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.11"/>
      <geometry><cylinder radius="0.035" length="0.22"/></geometry>
    </visual>
  </link>
  <joint name="shoulder_rotation" type="revolute">
    <origin xyz="0 0 -0.08" rpy="0 0 0"/>
    <parent link="shoulder_flexion_link"/>
    <child link="upper_arm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.4" effort="30" velocity="2.5"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>

  <!-- upper-arm length adjustment (lead screw): the slider moves down the tube -->
  <link name="upper_arm_slider_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.07" rpy="0 0 0"/>
      <mass value="0.42"/>
      <inertia ixx="0.0007735" ixy="0" ixz="0" iyy="0.0007735" iyz="0" izz="0.000175"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.07"/>
      <geometry><box size="0.05 0.05 0.14"/></geometry>
    </visual>
  </link>
  <joint name="upper_arm_length" type="prismatic">
    <origin xyz="0 0 -0.16" rpy="0 0 0"/>
    <parent link="upper_arm_link"/>
    <child link="upper_arm_slider_link"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.0" upper="0.08" effort="150" velocity="0.02"/>
    <dynamics damping="40.0"/>
  </joint>

  <!-- elbow motor with harmonic drive on the slider: 0.58 kg cylinder along y -->
  <link name="elbow_motor_link">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <mass value="0.58"/>
      <inertia ixx="0.000468833" ixy="0" ixz="0" iyy="0.000468833" iyz="0" izz="0.000464"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.07"/></geometry>
    </visual>
  </link>
  <joint name="elbow_motor_mount" type="fixed">
    <origin xyz="0 -0.045 -0.14" rpy="0 0 0"/>
    <parent link="upper_arm_slider_link"/>
    <child link="elbow_motor_link"/>
  </joint>

  <!-- IMU board on the upper arm: 12 g -->
  <link name="upper_arm_imu_link">
    <inertial>
      <origin xyz="0 0 0.002" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="4.64e-07" ixy="0" ixz="0" iyy="6.89e-07" iyz="0" izz="1.025e-06"/>
    </inertial>
  </link>
  <joint name="upper_arm_imu_mount" type="fixed">
    <origin xyz="0.04 0 -0.1" rpy="0 1.5707963267948966 0"/>
    <parent link="upper_arm_link"/>
    <child link="upper_arm_imu_link"/>
  </joint>

  <!-- where the upper-arm cuff holds the arm (massless frame) -->
  <link name="upper_arm_cuff_frame"/>
  <joint name="upper_arm_cuff" type="fixed">
    <origin xyz="-0.05 0 -0.12" rpy="0 0 0"/>
    <parent link="upper_arm_link"/>
    <child link="upper_arm_cuff_frame"/>
  </joint>

  <!-- forearm tube with cuff: 0.95 kg tube r 0.02 - 0.03, 0.20 long -->
  <link name="forearm_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.1" rpy="0 0 0"/>
      <mass value="0.95"/>
      <inertia ixx="0.00347542" ixy="0" ixz="0" iyy="0.00347542" iyz="0" izz="0.0006175"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.1"/>
      <geometry><cylinder radius="0.03" length="0.20"/></geometry>
    </visual>
  </link>
  <joint name="elbow_flexion" type="revolute">
    <origin xyz="0 0 -0.14" rpy="0 0 0"/>
    <parent link="upper_arm_slider_link"/>
    <child link="forearm_link"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="2.4" effort="30" velocity="2.5"/>
    <dynamics damping="0.4" friction="0.15"/>
  </joint>

  <!-- where the forearm cuff holds the arm (massless frame) -->
  <link name="forearm_cuff_frame"/>
  <joint name="forearm_cuff" type="fixed">
    <origin xyz="-0.045 0 -0.12" rpy="0 0 0"/>
    <parent link="forearm_link"/>
    <child link="forearm_cuff_frame"/>
  </joint>

  <!-- six-axis force/torque sensor in the load path: 0.22 kg cylinder r 0.04, h 0.035 -->
  <link name="forearm_ft_sensor_link">
    <inertial>
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <mass value="0.22"/>
      <inertia ixx="0.000110458" ixy="0" ixz="0" iyy="0.000110458" iyz="0" izz="0.000176"/>
    </inertial>
  </link>
  <joint name="forearm_ft_mount" type="fixed">
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <parent link="forearm_link"/>
    <child link="forearm_ft_sensor_link"/>
  </joint>

  <!-- pronation/supination ring bearing and motor: 0.48 kg cylinder r 0.05, h 0.05 -->
  <link name="wrist_pronation_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.025" rpy="0 0 0"/>
      <mass value="0.48"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0006"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.025"/>
      <geometry><cylinder radius="0.05" length="0.05"/></geometry>
    </visual>
  </link>
  <joint name="wrist_pronation" type="revolute">
    <origin xyz="0 0 -0.035" rpy="0 0 0"/>
    <parent link="forearm_ft_sensor_link"/>
    <child link="wrist_pronation_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.4" upper="1.4" effort="8" velocity="3.0"/>
    <dynamics damping="0.1" friction="0.05"/>
  </joint>

  <!-- handle: 0.31 kg cylinder r 0.018, 0.12 long, held across the palm (along y) -->
  <link name="hand_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.08" rpy="1.5707963267948966 0 0"/>
      <mass value="0.31"/>
      <inertia ixx="0.00039711" ixy="0" ixz="0" iyy="0.00039711" iyz="0" izz="5.022e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.08" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.018" length="0.12"/></geometry>
    </visual>
  </link>
  <joint name="wrist_flexion" type="revolute">
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <parent link="wrist_pronation_link"/>
    <child link="hand_link"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.1" upper="1.1" effort="6" velocity="3.0"/>
    <dynamics damping="0.08" friction="0.05"/>
  </joint>

  <!-- grasp point at the handle centre and the hand IMU (massless frames) -->
  <link name="tool0"/>
  <joint name="tool0_mount" type="fixed">
    <origin xyz="0 0 -0.08" rpy="0 0 0"/>
    <parent link="hand_link"/>
    <child link="tool0"/>
  </joint>
  <link name="hand_imu_frame"/>
  <joint name="hand_imu_mount" type="fixed">
    <origin xyz="0.02 0 -0.03" rpy="0 -1.5707963267948966 0"/>
    <parent link="hand_link"/>
    <child link="hand_imu_frame"/>
  </joint>

  <transmission name="elbow_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow_flexion"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="elbow_motor"><mechanicalReduction>100</mechanicalReduction></actuator>
  </transmission>
</robot>
