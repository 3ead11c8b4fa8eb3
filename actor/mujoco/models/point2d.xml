<!-- point2d: a 1 kg point mass on a 2 m x 2 m plane, for fast learning tests.
     Two limited slide joints (x, y) in [-1, 1] m with viscous damping 2 N s/m, two motors with
     gear 8 N and ctrlrange [-1, 1] (so the terminal speed is 4 m/s and a full-force action crosses
     the arena in ~18 env steps of 0.05 s). Gravity off, contacts off. Written for tdm; units SI. -->
<mujoco model="point2d">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 0" integrator="Euler">
    <flag contact="disable"/>
  </option>

  <default>
    <joint type="slide" damping="2" range="-1 1"/>
    <geom contype="0" conaffinity="0"/>
    <motor gear="8" ctrlrange="-1 1"/>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="1.2 1.2 0.1" pos="0 0 -0.05" rgba="0.85 0.85 0.85 1"/>
    <geom name="wall_px" type="box" size="0.02 1.02 0.04" pos="1.07 0 0" rgba="0.4 0.4 0.4 1"/>
    <geom name="wall_nx" type="box" size="0.02 1.02 0.04" pos="-1.07 0 0" rgba="0.4 0.4 0.4 1"/>
    <geom name="wall_py" type="box" size="1.09 0.02 0.04" pos="0 1.07 0" rgba="0.4 0.4 0.4 1"/>
    <geom name="wall_ny" type="box" size="1.09 0.02 0.04" pos="0 -1.07 0" rgba="0.4 0.4 0.4 1"/>

    <body name="point" pos="0 0 0">
      <joint name="x" axis="1 0 0"/>
      <joint name="y" axis="0 1 0"/>
      <geom name="point" type="sphere" size="0.05" mass="1" rgba="0.2 0.4 0.9 1"/>
    </body>

    <!-- visual-only goal marker: a massless mocap body (no dofs, no contacts) -->
    <body name="goal" mocap="true" pos="0 0 0">
      <geom name="goal" type="cylinder" size="0.05 0.002" rgba="0.9 0.2 0.2 0.6" density="0"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="x" joint="x"/>
    <motor name="y" joint="y"/>
  </actuator>
</mujoco>
