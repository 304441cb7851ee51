<?xml version="1.0"?>
<!-- assets/urdf/arm7.urdf with collision geometry on its last links, for sacsim's push-arm7
     task: the wrist (links 5 to 7) as the cylinders they are drawn with, and the tool as a sphere
     of 3 cm, the surface that pushes; friction 0.5. Everything else as arm7.urdf: a seven-joint
     spatial arm in the proportions of the KUKA LBR iiwa 14 R820, authored from primitives: the published distances between joint axes
     (0.36 m base to A2, 0.42 m A2 to A4, 0.40 m A4 to A6, 0.126 m A6 to the flange), joint ranges
     (A1, A3, A5 +-170 deg, A2, A4, A6 +-120 deg, A7 +-175 deg), maximum torques (320, 320, 176,
     176, 110, 40, 40 N m) and speeds (85, 85, 100, 75, 130, 135, 135 deg/s), and link masses and
     inertias of the public iiwa14 description (about 21.5 kg moving, 5 kg base). Joints roll
     (z) and pitch (y) alternately; at q = 0 the arm points straight up. Viscous damping and
     armature stand in for the gearboxes. Fixed base, gravity along -z. -->
<robot name="arm7_push" xmlns:sacsim="urn:sacsim">
  <material name="orange"><color rgba="0.95 0.45 0.05 1"/></material>
  <material name="grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <link name="link0">
    <inertial><origin xyz="-0.1 0 0.07" rpy="0 0 0"/><mass value="5"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/></inertial>
    <visual><origin xyz="0 0 0.07875" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.1575"/></geometry><material name="dark"/></visual>
  </link>
  <link name="link1">
    <inertial><origin xyz="0 0 0.12" rpy="0 0 0"/><mass value="4"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.02"/></inertial>
    <visual><origin xyz="0 0 0.10125" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.2025"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.081"/></geometry><material name="grey"/></visual>
  </link>
  <link name="link2">
    <inertial><origin xyz="0 0 0.06" rpy="0 0 0"/><mass value="4"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.044" iyz="0" izz="0.018"/></inertial>
    <visual><origin xyz="0 0 0.10225" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.2045"/></geometry><material name="orange"/></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0756"/></geometry><material name="orange"/></visual>
  </link>
  <link name="link3">
    <inertial><origin xyz="0 0 0.13" rpy="0 0 0"/><mass value="3"/><inertia ixx="0.08" ixy="0" ixz="0" iyy="0.075" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.2155"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0702"/></geometry><material name="grey"/></visual>
  </link>
  <link name="link4">
    <inertial><origin xyz="0 0 0.06" rpy="0 0 0"/><mass value="2.7"/><inertia ixx="0.03" ixy="0" ixz="0" iyy="0.029" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0.09225" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.1845"/></geometry><material name="orange"/></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0702"/></geometry><material name="orange"/></visual>
  </link>
  <link name="link5">
    <inertial><origin xyz="0 0 0.08" rpy="0 0 0"/><mass value="1.7"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.005"/></inertial>
    <visual><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.2155"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0648"/></geometry><material name="grey"/></visual>
      <collision><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.2155"/></geometry></collision>
    <sacsim:friction value="0.5"/>
  </link>
  <link name="link6">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.8"/><inertia ixx="0.005" ixy="0" ixz="0" iyy="0.0047" iyz="0" izz="0.0036"/></inertial>
    <visual><origin xyz="0 0 0.0405" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.081"/></geometry><material name="orange"/></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0648"/></geometry><material name="orange"/></visual>
      <collision><origin xyz="0 0 0.0405" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.081"/></geometry></collision>
    <sacsim:friction value="0.5"/>
  </link>
  <link name="link7">
    <inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.045"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.0486"/></geometry><material name="grey"/></visual>
      <collision><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.045"/></geometry></collision>
    <sacsim:friction value="0.5"/>
  </link>
  <link name="tool">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.03"/></geometry><material name="dark"/></visual>
      <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.03"/></geometry></collision>
    <sacsim:friction value="0.5"/>
  </link>
  <joint name="a1" type="revolute">
    <parent link="link0"/><child link="link1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="320" velocity="1.4835"/>
    <dynamics damping="2"/>
    <sacsim:armature value="0.5"/>
  </joint>
  <joint name="a2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="320" velocity="1.4835"/>
    <dynamics damping="2"/>
    <sacsim:armature value="0.5"/>
  </joint>
  <joint name="a3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="176" velocity="1.7453"/>
    <dynamics damping="1"/>
    <sacsim:armature value="0.3"/>
  </joint>
  <joint name="a4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="176" velocity="1.3090"/>
    <dynamics damping="1"/>
    <sacsim:armature value="0.3"/>
  </joint>
  <joint name="a5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="110" velocity="2.2689"/>
    <dynamics damping="0.5"/>
    <sacsim:armature value="0.1"/>
  </joint>
  <joint name="a6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="40" velocity="2.3562"/>
    <dynamics damping="0.2"/>
    <sacsim:armature value="0.05"/>
  </joint>
  <joint name="a7" type="revolute">
    <parent link="link6"/><child link="link7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.054326" upper="3.054326" effort="40" velocity="2.3562"/>
    <dynamics damping="0.2"/>
    <sacsim:armature value="0.05"/>
  </joint>
  <joint name="flange" type="fixed"><parent link="link7"/><child link="tool"/><origin xyz="0 0 0.045" rpy="0 0 0"/></joint>
</robot>
