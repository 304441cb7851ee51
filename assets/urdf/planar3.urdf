<?xml version="1.0"?>
<!-- A planar three-link arm with torque control, authored from primitives for sacsim's
     reach-planar3 task. Links of 0.25, 0.20 and 0.15 m (0.6 m reach) as aluminium tubes with
     their joint motors: 1.5, 1.0 and 0.5 kg, inertia of a solid cylinder of the link's radius.
     Hinges about z at z = 0.05, so gravity (-z) does no work; effort limits 20, 12, 6 N m,
     viscous damping 1.0, 0.6, 0.3 N m s/rad and reflected rotor inertia (armature) 0.05, 0.03,
     0.01 kg m^2, as small harmonic-drive servos give; ranges +-2.9 (shoulder) and +-2.6 rad. -->
<robot name="planar3" xmlns:sacsim="urn:sacsim">
  <material name="link"><color rgba="0.85 0.45 0.1 1"/></material>
  <material name="joint"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="tip"><color rgba="0.0 0.8 0.6 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.05"/></geometry><material name="joint"/></visual>
  </link>
  <link name="upper">
    <inertial><origin xyz="0.125 0 0" rpy="0 0 0"/><mass value="1.5"/><inertia ixx="0.00091875" ixy="0" ixz="0" iyy="0.00827187" iyz="0" izz="0.00827187"/></inertial>
    <visual><origin xyz="0.125 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.035" length="0.25"/></geometry><material name="link"/></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.0455" length="0.084"/></geometry><material name="joint"/></visual>
  </link>
  <link name="fore">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/><inertia ixx="0.00045" ixy="0" ixz="0" iyy="0.00355833" iyz="0" izz="0.00355833"/></inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.03" length="0.2"/></geometry><material name="link"/></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.039" length="0.072"/></geometry><material name="joint"/></visual>
  </link>
  <link name="hand">
    <inertial><origin xyz="0.075 0 0" rpy="0 0 0"/><mass value="0.5"/><inertia ixx="0.00015625" ixy="0" ixz="0" iyy="0.00101563" iyz="0" izz="0.00101563"/></inertial>
    <visual><origin xyz="0.075 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.025" length="0.15"/></geometry><material name="link"/></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.0325" length="0.06"/></geometry><material name="joint"/></visual>
  </link>
  <link name="tip">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="5e-6" ixy="0" ixz="0" iyy="5e-6" iyz="0" izz="5e-6"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="tip"/></visual>
  </link>
  <joint name="joint0" type="revolute">
    <parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="20" velocity="6.0"/>
    <dynamics damping="1"/>
    <sacsim:armature value="0.05"/>
  </joint>
  <joint name="joint1" type="revolute">
    <parent link="upper"/><child link="fore"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="12" velocity="6.0"/>
    <dynamics damping="0.6"/>
    <sacsim:armature value="0.03"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="fore"/><child link="hand"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="6" velocity="6.0"/>
    <dynamics damping="0.3"/>
    <sacsim:armature value="0.01"/>
  </joint>
  <joint name="tip_joint" type="fixed"><parent link="hand"/><child link="tip"/><origin xyz="0.15 0 0" rpy="0 0 0"/></joint>
</robot>
