<?xml version="1.0"?>
<!-- The two-link planar arm of the Reacher task, mirroring the reference MuJoCo model
     (Gymnasium reacher.xml): capsules of radius 0.01 and length 0.1 at density 1000, a fingertip
     sphere 0.11 along the second link, hinges about z at z = 0.01, armature 1 and damping 1 on
     both joints, gear 200, elbow limited to [-3, 3] rad by a soft limit like the reference's. Gravity acts along -z, across the hinges,
     so it does no work. Joints carry no friction; the arm makes no contacts. -->
<robot name="reacher" xmlns:sacsim="urn:sacsim">
  <material name="arm"><color rgba="0.0 0.4 0.6 1"/></material>
  <material name="tip"><color rgba="0.0 0.8 0.6 1"/></material>
  <material name="base"><color rgba="0.4 0.4 0.4 1"/></material>

  <link name="base">
    <visual>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><capsule radius="0.011" length="0.02"/></geometry>
      <material name="base"/>
    </visual>
  </link>

  <link name="body0">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.0356047167"/>
      <inertia ixx="1.738348e-6" ixy="0" ixz="0" iyy="3.917566e-5" iyz="0" izz="3.917566e-5"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.1"/></geometry>
      <material name="arm"/>
    </visual>
  </link>

  <link name="body1">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.0356047167"/>
      <inertia ixx="1.738348e-6" ixy="0" ixz="0" iyy="3.917566e-5" iyz="0" izz="3.917566e-5"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.1"/></geometry>
      <material name="arm"/>
    </visual>
  </link>

  <link name="fingertip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0041887902"/>
      <inertia ixx="1.675516e-7" ixy="0" ixz="0" iyy="1.675516e-7" iyz="0" izz="1.675516e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="tip"/>
    </visual>
  </link>

  <joint name="joint0" type="continuous">
    <parent link="base"/>
    <child link="body0"/>
    <origin xyz="0 0 0.01" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="1.0"/>
    <sacsim:armature value="1.0"/>
  </joint>

  <joint name="joint1" type="revolute">
    <parent link="body0"/>
    <child link="body1"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="200" velocity="1000"/>
    <dynamics damping="1.0"/>
    <sacsim:armature value="1.0"/>
    <!-- The reference's elbow limit is soft (MuJoCo's default solref 0.02 1, solimp 0.9 0.95
         0.001 0.5 2). sacsim integrates the same constraint model implicitly (backward Euler),
         which adds damping, so its time constant and damping ratio are calibrated on the 15
         recorded cases that press the limit: 0.0225 0.8 sits in the middle of the basin of the
         worst mean fingertip error (ARCHITECTURE.md, docs/bench/limit_calibration.txt). -->
    <sacsim:soft_limit solref="0.0225 0.8" solimp="0.9 0.95 0.001 0.5 2"/>
  </joint>

  <joint name="fingertip_joint" type="fixed">
    <parent link="body1"/>
    <child link="fingertip"/>
    <origin xyz="0.11 0 0" rpy="0 0 0"/>
  </joint>

  <transmission name="joint0_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint0"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint0_motor"><mechanicalReduction>200</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint1_motor"><mechanicalReduction>200</mechanicalReduction></actuator>
  </transmission>
</robot>
