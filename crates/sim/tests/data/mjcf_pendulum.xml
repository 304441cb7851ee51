<!-- A hinge pendulum for crates/sim/tests/mjcf.rs: a capsule arm and a sphere bob on a hinge about
     y, damping and armature on the joint, masses from the geoms (inertiafromgeom). Its MuJoCo
     trajectory is mjcf_pendulum_mujoco.json, written by record_mjcf_pendulum.py. -->
<mujoco model="pendulum">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option gravity="0 0 -9.81" timestep="0.0005" integrator="RK4"/>
  <worldbody>
    <body name="arm" pos="0 0 1">
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.05" armature="0.01"/>
      <geom name="rod" type="capsule" fromto="0 0 0 0.3 0 -0.3" size="0.02" density="1000"/>
      <body name="bob" pos="0.3 0 -0.3">
        <geom name="ball" type="sphere" size="0.06" density="2000"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="m" joint="hinge" gear="2" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
