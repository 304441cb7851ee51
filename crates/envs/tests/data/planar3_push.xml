<!-- tests/data/planar3.xml with a colliding tip (a 2 cm sphere, MuJoCo's default contype and
     conaffinity of 1) and no actuators, for crates/envs/tests/push.rs: an MJCF arm in a push task.
     The links' geoms stay out of collision (contype 0), as Pusher-v5 keeps its upper arm. -->
<mujoco model="planar3_push">
  <compiler angle="radian"/>
  <worldbody>
    <body name="base">
      <geom type="cylinder" pos="0 0 0.025" size="0.06 0.025" contype="0" conaffinity="0"/>
      <body name="upper" pos="0 0 0.05">
        <joint name="joint0" type="hinge" axis="0 0 1" limited="true" range="-2.9 2.9" damping="1" armature="0.05"/>
        <inertial pos="0.125 0 0" mass="1.5" diaginertia="0.00091875 0.00827187 0.00827187"/>
        <geom type="cylinder" fromto="0 0 0 0.25 0 0" size="0.035" contype="0" conaffinity="0"/>
        <body name="fore" pos="0.25 0 0">
          <joint name="joint1" type="hinge" axis="0 0 1" limited="true" range="-2.6 2.6" damping="0.6" armature="0.03"/>
          <inertial pos="0.1 0 0" mass="1" diaginertia="0.00045 0.00355833 0.00355833"/>
          <geom type="cylinder" fromto="0 0 0 0.2 0 0" size="0.03" contype="0" conaffinity="0"/>
          <body name="hand" pos="0.2 0 0">
            <joint name="joint2" type="hinge" axis="0 0 1" limited="true" range="-2.6 2.6" damping="0.3" armature="0.01"/>
            <inertial pos="0.075 0 0" mass="0.5" diaginertia="0.00015625 0.00101563 0.00101563"/>
            <geom type="cylinder" fromto="0 0 0 0.15 0 0" size="0.025" contype="0" conaffinity="0"/>
            <body name="tip" pos="0.15 0 0">
              <inertial pos="0 0 0" mass="0.05" diaginertia="5e-6 5e-6 5e-6"/>
              <geom type="sphere" size="0.02" friction="0.5"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
