<?xml version="1.0"?>
<!-- One link turning about the vertical z axis (gravity does no work on it). Its inertia about
     the axis is izz + m d^2 = 0.01 + 2 * 0.1^2 = 0.03 kg m^2; armature 0.02; gear 2. -->
<robot name="spinner" xmlns:sacsim="urn:sacsim">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <dynamics damping="0.05"/>
    <sacsim:armature value="0.02"/>
  </joint>
  <transmission name="t">
    <joint name="spin"/>
    <actuator name="m"><mechanicalReduction>2</mechanicalReduction></actuator>
  </transmission>
</robot>
