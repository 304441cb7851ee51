<!-- A joint that moves no mass (spin) above a slide that lifts a ball: the chain engine refuses it, so soft contacts and MuJoCo's Euler on rapier do (crates/sim/tests/soft_contacts.rs, physics.rs). -->
<robot name="idle" xmlns:sacsim="urn:sacsim"><link name="base"/><link name="empty"/>
<link name="ball"><inertial><mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
<collision><geometry><sphere radius="0.05"/></geometry></collision><sacsim:friction value="0"/></link>
<joint name="spin" type="revolute"><parent link="base"/><child link="empty"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<joint name="lift" type="prismatic"><parent link="base"/><child link="ball"/><origin xyz="0 0 0.05"/><axis xyz="0 0 1"/><dynamics damping="5"/></joint>
</robot>
