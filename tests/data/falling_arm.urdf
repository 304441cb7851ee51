<?xml version="1.0"?>
<!-- A 1 kg point mass on a massless 0.5 m arm, hinged about y and horizontal at q = 0: released,
     it falls; its motion compares with any other simulator's. -->
<robot name="falling_arm">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0.5 0 0"/><mass value="1"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="hinge" type="continuous">
    <parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
  </joint>
</robot>
