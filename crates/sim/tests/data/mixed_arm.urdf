<?xml version="1.0"?>
<!-- A test arm with every supported joint type, a mimic joint, and mesh geometry referenced
     relative to this file (meshes/base.stl, one triangle: a path for rendering). -->
<robot name="mixed_arm" xmlns:sacsim="urn:sacsim">
  <link name="world"/>
  <link name="base">
    <inertial><origin xyz="0 0 0.05"/><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><geometry><mesh filename="meshes/base.stl" scale="0.001 0.001 0.001"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/base.stl"/></geometry></collision>
  </link>
  <link name="turntable">
    <inertial><origin xyz="0 0 0.02"/><mass value="1"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.006"/></inertial>
    <visual><geometry><cylinder radius="0.1" length="0.04"/></geometry></visual>
  </link>
  <link name="upper">
    <inertial><origin xyz="0.2 0 0"/><mass value="1.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><origin xyz="0.2 0 0" rpy="0 1.5707963 0"/><geometry><capsule radius="0.03" length="0.4"/></geometry></visual>
  </link>
  <link name="slider">
    <inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><geometry><box size="0.05 0.05 0.1"/></geometry></visual>
  </link>
  <link name="finger">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <link name="tool"/>
  <joint name="mount" type="fixed"><parent link="world"/><child link="base"/><origin xyz="0 0 0.1"/></joint>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="turntable"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="turntable"/><child link="upper"/><origin xyz="0 0 0.04"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="50" velocity="3"/>
    <sacsim:armature value="0.01"/>
  </joint>
  <joint name="extend" type="prismatic">
    <parent link="upper"/><child link="slider"/><origin xyz="0.4 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.05" upper="0.1" effort="20" velocity="0.5"/>
  </joint>
  <joint name="grip" type="prismatic">
    <parent link="slider"/><child link="finger"/><origin xyz="0 0 -0.05"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.02" effort="5" velocity="0.1"/>
    <mimic joint="extend" multiplier="0.1"/>
  </joint>
  <joint name="tool_frame" type="fixed"><parent link="slider"/><child link="tool"/><origin xyz="0 0 -0.1"/></joint>
  <transmission name="shoulder_tr"><joint name="shoulder"/><actuator name="m"><mechanicalReduction>50</mechanicalReduction></actuator></transmission>
</robot>
