<!-- pusher2d: TDM's 3-link planar pusher (REFERENCE.md §5.5), written for tdm; units SI.
     Three hinge joints about z, each link a 0.4 m capsule (r 0.06), damping 1, armature 0.04;
     a gripper body `distal_4` at the end (a base and two splayed fingers) whose centre of
     mass is the "hand". A nearly
     massless puck (cylinder r 0.1, density 1e-5) on two damped slide joints (damping 0.5,
     armature 0.04), so its motion is set by the damping when the arm pushes it. Motors gear 1,
     ctrlrange [-3, 3] N m. timestep 0.01 s, Euler, gravity off; frame_skip 5 (in the task).
     The base link is turned -45 degrees, so the arm rests pointing down-right with the hand
     just beyond the puck's reset box (x 0.3..0.8, y -0.8..-0.3). -->
<mujoco model="pusher2d">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 0" integrator="Euler" iterations="20"/>

  <default>
    <joint type="hinge" axis="0 0 1" damping="1" armature="0.04"/>
    <geom friction=".8 .1 .1" density="300" condim="1" contype="1" conaffinity="1" rgba="0.3 0.5 0.8 1"/>
    <motor gear="1" ctrlrange="-3 3"/>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="1.6 1.6 0.1" pos="0 0 -0.1" contype="0" conaffinity="0"
          rgba="0.85 0.85 0.85 1"/>

    <body name="proximal_1" pos="0 0 0" euler="0 0 -0.785">
      <joint name="proximal_j_1" range="-2.5 2.5"/>
      <geom name="proximal_1" type="capsule" fromto="0 0 0 0.4 0 0" size="0.06"/>
      <body name="distal_1" pos="0.4 0 0">
        <joint name="distal_j_1" range="-2.3213 2.3"/>
        <geom name="distal_1" type="capsule" fromto="0 0 0 0.4 0 0" size="0.06"/>
        <body name="distal_2" pos="0.4 0 0">
          <joint name="distal_j_2" range="-2.3213 2.3"/>
          <geom name="distal_2" type="capsule" fromto="0 0 0 0.4 0 0" size="0.06"/>
          <body name="distal_4" pos="0.4 0 0">
            <!-- the gripper: a base across the arm and two short fingers splayed into a funnel
                 (0.22 m between them at the base, 0.32 m at the tips) that centres a pushed
                 puck. Its centre of mass is the "hand": a puck against the base is 0.14 m
                 from it, inside the stage heuristic's 0.2 m. -->
            <geom name="gripper_base" type="capsule" fromto="0 -0.15 0 0 0.15 0" size="0.04" rgba="0.8 0.4 0.2 1"/>
            <geom name="gripper_left" type="capsule" fromto="0 0.15 0 0.1 0.2 0" size="0.04" rgba="0.8 0.4 0.2 1"/>
            <geom name="gripper_right" type="capsule" fromto="0 -0.15 0 0.1 -0.2 0" size="0.04" rgba="0.8 0.4 0.2 1"/>
          </body>
        </body>
      </body>
    </body>

    <body name="puck" pos="0 0 0">
      <joint name="puck_x" type="slide" axis="1 0 0" damping="0.5" armature="0.04"/>
      <joint name="puck_y" type="slide" axis="0 1 0" damping="0.5" armature="0.04"/>
      <geom name="puck" type="cylinder" size="0.1 0.05" density="0.00001" rgba="0.9 0.9 0.2 1"/>
    </body>

    <!-- visual-only goal markers (mocap: no dofs, no contacts) -->
    <body name="goal" mocap="true" pos="-0.5 0 0">
      <geom name="goal" type="cylinder" size="0.1 0.002" contype="0" conaffinity="0" density="0"
            rgba="0.2 0.9 0.2 0.5"/>
    </body>
    <body name="hand_goal" mocap="true" pos="-0.5 0 0">
      <geom name="hand_goal" type="sphere" size="0.04" contype="0" conaffinity="0" density="0"
            rgba="0.8 0.4 0.2 0.4"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="proximal_j_1" joint="proximal_j_1"/>
    <motor name="distal_j_1" joint="distal_j_1"/>
    <motor name="distal_j_2" joint="distal_j_2"/>
  </actuator>
</mujoco>
