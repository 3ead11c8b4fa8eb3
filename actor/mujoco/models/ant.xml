<!-- ant: a four-legged walker for the target-position tasks (TDM Fig. 2d, 2e), written for tdm
     from the published facts of gym's Ant and TDM's low-gear variant (docs/reference.md §5.3, §5.8):
     RK4 at 0.01 s with gravity, a torso sphere of radius 0.25 on a free joint, four legs of three
     capsules (radius 0.08, density 5) with a hip hinge about z (+-30 deg) and an ankle hinge
     (30..70 deg), joints with armature 1 and damping 1, friction 1 0.5 0.5, margin 0.01, contacts
     with the floor only, and 8
     motors with ctrlrange [-1, 1] and gear 30 (TDM's low gear ratio). As in the original model,
     qpos0 puts the ankles at 0, outside their range, so the limits push them in from step 0.
     Units SI; angles in degrees in this file (compiler angle="degree"). -->
<mujoco model="ant">
  <compiler angle="degree" autolimits="true" inertiafromgeom="true"/>
  <option timestep="0.01" gravity="0 0 -9.81" integrator="RK4"/>

  <default>
    <joint armature="1" damping="1" limited="true"/>
    <!-- contype 1, conaffinity 0 as gym's: a body geom meets only the floor (conaffinity 1) -->
    <geom density="5" friction="1 0.5 0.5" condim="3" margin="0.01" contype="1" conaffinity="0" rgba="0.8 0.6 0.4 1"/>
    <motor ctrlrange="-1 1" gear="30"/>
  </default>

  <worldbody>
    <light pos="0 0 5" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="40 40 0.1" pos="0 0 0" conaffinity="1" rgba="0.8 0.9 0.8 1"/>
    <body name="torso" pos="0 0 0.75">
      <joint name="root" type="free" limited="false" armature="0" damping="0" margin="0.01"/>
      <geom name="torso" type="sphere" size="0.25"/>
      <!-- leg 1: front left (+x, +y) -->
      <body name="leg1" pos="0 0 0">
        <geom name="hip1_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0"/>
        <body name="thigh1" pos="0.2 0.2 0">
          <joint name="hip_1" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="thigh1_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0"/>
          <body name="shin1" pos="0.2 0.2 0">
            <joint name="ankle_1" type="hinge" axis="-1 1 0" range="30 70"/>
            <geom name="shin1_geom" type="capsule" size="0.08" fromto="0 0 0 0.4 0.4 0"/>
          </body>
        </body>
      </body>
      <!-- leg 2: front right (-x, +y) -->
      <body name="leg2" pos="0 0 0">
        <geom name="hip2_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0"/>
        <body name="thigh2" pos="-0.2 0.2 0">
          <joint name="hip_2" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="thigh2_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0"/>
          <body name="shin2" pos="-0.2 0.2 0">
            <joint name="ankle_2" type="hinge" axis="1 1 0" range="-70 -30"/>
            <geom name="shin2_geom" type="capsule" size="0.08" fromto="0 0 0 -0.4 0.4 0"/>
          </body>
        </body>
      </body>
      <!-- leg 3: back right (-x, -y) -->
      <body name="leg3" pos="0 0 0">
        <geom name="hip3_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0"/>
        <body name="thigh3" pos="-0.2 -0.2 0">
          <joint name="hip_3" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="thigh3_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0"/>
          <body name="shin3" pos="-0.2 -0.2 0">
            <joint name="ankle_3" type="hinge" axis="-1 1 0" range="-70 -30"/>
            <geom name="shin3_geom" type="capsule" size="0.08" fromto="0 0 0 -0.4 -0.4 0"/>
          </body>
        </body>
      </body>
      <!-- leg 4: back left (+x, -y) -->
      <body name="leg4" pos="0 0 0">
        <geom name="hip4_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0"/>
        <body name="thigh4" pos="0.2 -0.2 0">
          <joint name="hip_4" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="thigh4_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0"/>
          <body name="shin4" pos="0.2 -0.2 0">
            <joint name="ankle_4" type="hinge" axis="1 1 0" range="30 70"/>
            <geom name="shin4_geom" type="capsule" size="0.08" fromto="0 0 0 0.4 -0.4 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="hip_4" joint="hip_4"/>
    <motor name="ankle_4" joint="ankle_4"/>
    <motor name="hip_1" joint="hip_1"/>
    <motor name="ankle_1" joint="ankle_1"/>
    <motor name="hip_2" joint="hip_2"/>
    <motor name="ankle_2" joint="ankle_2"/>
    <motor name="hip_3" joint="hip_3"/>
    <motor name="ankle_3" joint="ankle_3"/>
  </actuator>
</mujoco>
