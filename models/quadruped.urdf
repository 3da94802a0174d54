<?xml version="1.0"?>
<!-- 20-DOF quadruped of Tran et al. (IROS 2009), Sec. IV: 4 legs x (hip roll,
     hip pitch, knee, ankle hinges + 1 passive slider). Dimensions, masses and
     conventions: see README.md next to this file. The slider spring is NOT here
     (Drake's URDF parser ignores spring attributes): cpg_drake.robot.AddQuadruped
     adds a PrismaticSpring for each slider. Frames: x forward, y left, z up. -->
<robot name="quadruped" xmlns:drake="http://drake.mit.edu">
  <material name="body_blue"><color rgba="0.20 0.30 0.45 1"/></material>
  <material name="motor_orange"><color rgba="0.90 0.50 0.10 1"/></material>
  <material name="link_silver"><color rgba="0.75 0.75 0.78 1"/></material>
  <material name="link_grey"><color rgba="0.50 0.52 0.55 1"/></material>
  <material name="shock_black"><color rgba="0.12 0.12 0.12 1"/></material>
  <material name="rubber_black"><color rgba="0.05 0.05 0.05 1"/></material>
  <material name="rod_chrome"><color rgba="0.85 0.85 0.90 1"/></material>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="110"/>
      <inertia ixx="1.122" ixy="0" ixz="0" iyy="6.765" iyz="0" izz="7.293"/>
    </inertial>
    <visual name="body_visual">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.84 0.3 0.18"/></geometry>
      <material name="body_blue"/>
    </visual>
    <collision name="body_collision">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.84 0.3 0.18"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>

  <!-- ===== LF: front, knee bends backward (knee < 0) ===== -->
  <link name="LF_hip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.00291667" iyz="0" izz="0.00291667"/>
    </inertial>
    <visual name="LF_hip_visual">
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="motor_orange"/>
    </visual>
    <visual name="LF_hip_pitch_motor_visual">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
      <material name="motor_orange"/>
    </visual>
  </link>
  <link name="LF_thigh">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0353583" ixy="0" ixz="0" iyy="0.0353583" iyz="0" izz="0.00245"/>
    </inertial>
    <visual name="LF_thigh_visual">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.32"/></geometry>
      <material name="link_silver"/>
    </visual>
    <visual name="LF_knee_motor_visual">
      <origin xyz="0 0 -0.32" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.07"/></geometry>
      <material name="motor_orange"/>
    </visual>
  </link>
  <link name="LF_shank">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0218958" ixy="0" ixz="0" iyy="0.0218958" iyz="0" izz="0.001125"/>
    </inertial>
    <visual name="LF_shank_visual">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.32"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual name="LF_ankle_motor_visual">
      <origin xyz="0 0 -0.32" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.06"/></geometry>
      <material name="motor_orange"/>
    </visual>
    <collision name="LF_shank_collision">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><drake:capsule radius="0.03" length="0.26"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <link name="LF_shock">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.000689583" ixy="0" ixz="0" iyy="0.000689583" iyz="0" izz="0.0003125"/>
    </inertial>
    <visual name="LF_shock_visual">
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.08"/></geometry>
      <material name="shock_black"/>
    </visual>
    <collision name="LF_shock_collision">
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><drake:capsule radius="0.025" length="0.03"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <link name="LF_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00018" ixy="0" ixz="0" iyy="0.00018" iyz="0" izz="0.00018"/>
    </inertial>
    <visual name="LF_rod_visual">
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.07"/></geometry>
      <material name="rod_chrome"/>
    </visual>
    <visual name="LF_foot_visual">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="rubber_black"/>
    </visual>
    <collision name="LF_foot_collision">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <joint name="LF_hip_roll" type="revolute">
    <parent link="body"/>
    <child link="LF_hip"/>
    <origin xyz="0.32 0.17 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="250" velocity="10"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="LF_hip_pitch" type="revolute">
    <parent link="LF_hip"/>
    <child link="LF_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="350" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="LF_knee" type="revolute">
    <parent link="LF_thigh"/>
    <child link="LF_shank"/>
    <origin xyz="0 0 -0.32" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="0.1" effort="350" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="LF_ankle" type="revolute">
    <parent link="LF_shank"/>
    <child link="LF_shock"/>
    <origin xyz="0 0 -0.32" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="150" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <!-- Passive shock absorber: q = compression (foot moves up), 0..0.05 m.
       Damping here; the spring is added in code (PrismaticSpring). -->
  <joint name="LF_slider" type="prismatic">
    <parent link="LF_shock"/>
    <child link="LF_foot"/>
    <origin xyz="0 0 -0.13" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.05" effort="0" velocity="5"/>
    <dynamics damping="1000"/>
  </joint>
  <transmission name="LF_hip_roll_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LF_hip_roll"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="LF_hip_roll_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="LF_hip_pitch_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LF_hip_pitch"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="LF_hip_pitch_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="LF_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LF_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="LF_knee_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="LF_ankle_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LF_ankle"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="LF_ankle_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>

  <!-- ===== RF: front, knee bends backward (knee < 0) ===== -->
  <link name="RF_hip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.00291667" iyz="0" izz="0.00291667"/>
    </inertial>
    <visual name="RF_hip_visual">
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="motor_orange"/>
    </visual>
    <visual name="RF_hip_pitch_motor_visual">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
      <material name="motor_orange"/>
    </visual>
  </link>
  <link name="RF_thigh">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0353583" ixy="0" ixz="0" iyy="0.0353583" iyz="0" izz="0.00245"/>
    </inertial>
    <visual name="RF_thigh_visual">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.32"/></geometry>
      <material name="link_silver"/>
    </visual>
    <visual name="RF_knee_motor_visual">
      <origin xyz="0 0 -0.32" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.07"/></geometry>
      <material name="motor_orange"/>
    </visual>
  </link>
  <link name="RF_shank">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0218958" ixy="0" ixz="0" iyy="0.0218958" iyz="0" izz="0.001125"/>
    </inertial>
    <visual name="RF_shank_visual">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.32"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual name="RF_ankle_motor_visual">
      <origin xyz="0 0 -0.32" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.06"/></geometry>
      <material name="motor_orange"/>
    </visual>
    <collision name="RF_shank_collision">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><drake:capsule radius="0.03" length="0.26"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <link name="RF_shock">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.000689583" ixy="0" ixz="0" iyy="0.000689583" iyz="0" izz="0.0003125"/>
    </inertial>
    <visual name="RF_shock_visual">
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.08"/></geometry>
      <material name="shock_black"/>
    </visual>
    <collision name="RF_shock_collision">
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><drake:capsule radius="0.025" length="0.03"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <link name="RF_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00018" ixy="0" ixz="0" iyy="0.00018" iyz="0" izz="0.00018"/>
    </inertial>
    <visual name="RF_rod_visual">
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.07"/></geometry>
      <material name="rod_chrome"/>
    </visual>
    <visual name="RF_foot_visual">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="rubber_black"/>
    </visual>
    <collision name="RF_foot_collision">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <joint name="RF_hip_roll" type="revolute">
    <parent link="body"/>
    <child link="RF_hip"/>
    <origin xyz="0.32 -0.17 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="250" velocity="10"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="RF_hip_pitch" type="revolute">
    <parent link="RF_hip"/>
    <child link="RF_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="350" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="RF_knee" type="revolute">
    <parent link="RF_thigh"/>
    <child link="RF_shank"/>
    <origin xyz="0 0 -0.32" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="0.1" effort="350" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="RF_ankle" type="revolute">
    <parent link="RF_shank"/>
    <child link="RF_shock"/>
    <origin xyz="0 0 -0.32" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="150" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <!-- Passive shock absorber: q = compression (foot moves up), 0..0.05 m.
       Damping here; the spring is added in code (PrismaticSpring). -->
  <joint name="RF_slider" type="prismatic">
    <parent link="RF_shock"/>
    <child link="RF_foot"/>
    <origin xyz="0 0 -0.13" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.05" effort="0" velocity="5"/>
    <dynamics damping="1000"/>
  </joint>
  <transmission name="RF_hip_roll_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RF_hip_roll"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="RF_hip_roll_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="RF_hip_pitch_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RF_hip_pitch"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="RF_hip_pitch_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="RF_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RF_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="RF_knee_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="RF_ankle_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RF_ankle"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="RF_ankle_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>

  <!-- ===== LH: hind, knee bends forward (knee > 0) ===== -->
  <link name="LH_hip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.00291667" iyz="0" izz="0.00291667"/>
    </inertial>
    <visual name="LH_hip_visual">
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="motor_orange"/>
    </visual>
    <visual name="LH_hip_pitch_motor_visual">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
      <material name="motor_orange"/>
    </visual>
  </link>
  <link name="LH_thigh">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0353583" ixy="0" ixz="0" iyy="0.0353583" iyz="0" izz="0.00245"/>
    </inertial>
    <visual name="LH_thigh_visual">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.32"/></geometry>
      <material name="link_silver"/>
    </visual>
    <visual name="LH_knee_motor_visual">
      <origin xyz="0 0 -0.32" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.07"/></geometry>
      <material name="motor_orange"/>
    </visual>
  </link>
  <link name="LH_shank">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0218958" ixy="0" ixz="0" iyy="0.0218958" iyz="0" izz="0.001125"/>
    </inertial>
    <visual name="LH_shank_visual">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.32"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual name="LH_ankle_motor_visual">
      <origin xyz="0 0 -0.32" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.06"/></geometry>
      <material name="motor_orange"/>
    </visual>
    <collision name="LH_shank_collision">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><drake:capsule radius="0.03" length="0.26"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <link name="LH_shock">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.000689583" ixy="0" ixz="0" iyy="0.000689583" iyz="0" izz="0.0003125"/>
    </inertial>
    <visual name="LH_shock_visual">
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.08"/></geometry>
      <material name="shock_black"/>
    </visual>
    <collision name="LH_shock_collision">
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><drake:capsule radius="0.025" length="0.03"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <link name="LH_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00018" ixy="0" ixz="0" iyy="0.00018" iyz="0" izz="0.00018"/>
    </inertial>
    <visual name="LH_rod_visual">
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.07"/></geometry>
      <material name="rod_chrome"/>
    </visual>
    <visual name="LH_foot_visual">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="rubber_black"/>
    </visual>
    <collision name="LH_foot_collision">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <joint name="LH_hip_roll" type="revolute">
    <parent link="body"/>
    <child link="LH_hip"/>
    <origin xyz="-0.32 0.17 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="250" velocity="10"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="LH_hip_pitch" type="revolute">
    <parent link="LH_hip"/>
    <child link="LH_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="350" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="LH_knee" type="revolute">
    <parent link="LH_thigh"/>
    <child link="LH_shank"/>
    <origin xyz="0 0 -0.32" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.1" upper="2.4" effort="350" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="LH_ankle" type="revolute">
    <parent link="LH_shank"/>
    <child link="LH_shock"/>
    <origin xyz="0 0 -0.32" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="150" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <!-- Passive shock absorber: q = compression (foot moves up), 0..0.05 m.
       Damping here; the spring is added in code (PrismaticSpring). -->
  <joint name="LH_slider" type="prismatic">
    <parent link="LH_shock"/>
    <child link="LH_foot"/>
    <origin xyz="0 0 -0.13" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.05" effort="0" velocity="5"/>
    <dynamics damping="1000"/>
  </joint>
  <transmission name="LH_hip_roll_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LH_hip_roll"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="LH_hip_roll_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="LH_hip_pitch_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LH_hip_pitch"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="LH_hip_pitch_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="LH_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LH_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="LH_knee_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="LH_ankle_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LH_ankle"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="LH_ankle_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>

  <!-- ===== RH: hind, knee bends forward (knee > 0) ===== -->
  <link name="RH_hip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.00291667" iyz="0" izz="0.00291667"/>
    </inertial>
    <visual name="RH_hip_visual">
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="motor_orange"/>
    </visual>
    <visual name="RH_hip_pitch_motor_visual">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
      <material name="motor_orange"/>
    </visual>
  </link>
  <link name="RH_thigh">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0353583" ixy="0" ixz="0" iyy="0.0353583" iyz="0" izz="0.00245"/>
    </inertial>
    <visual name="RH_thigh_visual">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.32"/></geometry>
      <material name="link_silver"/>
    </visual>
    <visual name="RH_knee_motor_visual">
      <origin xyz="0 0 -0.32" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.07"/></geometry>
      <material name="motor_orange"/>
    </visual>
  </link>
  <link name="RH_shank">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0218958" ixy="0" ixz="0" iyy="0.0218958" iyz="0" izz="0.001125"/>
    </inertial>
    <visual name="RH_shank_visual">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.32"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual name="RH_ankle_motor_visual">
      <origin xyz="0 0 -0.32" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.06"/></geometry>
      <material name="motor_orange"/>
    </visual>
    <collision name="RH_shank_collision">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><drake:capsule radius="0.03" length="0.26"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <link name="RH_shock">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.000689583" ixy="0" ixz="0" iyy="0.000689583" iyz="0" izz="0.0003125"/>
    </inertial>
    <visual name="RH_shock_visual">
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.08"/></geometry>
      <material name="shock_black"/>
    </visual>
    <collision name="RH_shock_collision">
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><drake:capsule radius="0.025" length="0.03"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <link name="RH_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00018" ixy="0" ixz="0" iyy="0.00018" iyz="0" izz="0.00018"/>
    </inertial>
    <visual name="RH_rod_visual">
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.07"/></geometry>
      <material name="rod_chrome"/>
    </visual>
    <visual name="RH_foot_visual">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="rubber_black"/>
    </visual>
    <collision name="RH_foot_collision">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.7"/>
        <drake:mu_static value="0.7"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <joint name="RH_hip_roll" type="revolute">
    <parent link="body"/>
    <child link="RH_hip"/>
    <origin xyz="-0.32 -0.17 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="250" velocity="10"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="RH_hip_pitch" type="revolute">
    <parent link="RH_hip"/>
    <child link="RH_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="350" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="RH_knee" type="revolute">
    <parent link="RH_thigh"/>
    <child link="RH_shank"/>
    <origin xyz="0 0 -0.32" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.1" upper="2.4" effort="350" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="RH_ankle" type="revolute">
    <parent link="RH_shank"/>
    <child link="RH_shock"/>
    <origin xyz="0 0 -0.32" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="150" velocity="12"/>
    <dynamics damping="0.5"/>
  </joint>
  <!-- Passive shock absorber: q = compression (foot moves up), 0..0.05 m.
       Damping here; the spring is added in code (PrismaticSpring). -->
  <joint name="RH_slider" type="prismatic">
    <parent link="RH_shock"/>
    <child link="RH_foot"/>
    <origin xyz="0 0 -0.13" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.05" effort="0" velocity="5"/>
    <dynamics damping="1000"/>
  </joint>
  <transmission name="RH_hip_roll_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RH_hip_roll"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="RH_hip_roll_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="RH_hip_pitch_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RH_hip_pitch"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="RH_hip_pitch_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="RH_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RH_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="RH_knee_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="RH_ankle_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RH_ankle"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="RH_ankle_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
