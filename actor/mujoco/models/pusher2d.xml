<!-- pusher2d: TDM's 3-link planar pusher, written for tdm from the facts of docs/reference.md §5.5
     (the authors' model behind the paper's Fig. 2b TDM curve); units SI, angles in rad.
     - A static palm at the origin (capsule r 0.12, standing along z) that only the puck hits.
     - Three hinges about z in the plane z = -0.075, each link a 0.4 m capsule (r 0.06), damping 1,
       armature 0.04. The links are turned +0.785, -0.785 and -1.57 rad against their parents, so
       at qpos = 0 the arm rests bent and the gripper's mouth faces -y, over the puck's reset box.
     - The gripper `distal_4`: a U of capsules r 0.04, a 0.4 m base across the arm and two
       straight 0.2 m fingers along its +x at y = +-0.2 (0.32 m of room for the 0.2 m puck).
       Its site `hand` sits 0.15 m into the mouth, where a seated puck's centre is; the
       observation's hand is that site.
     - A nearly massless puck (cylinder r 0.1, half-height 0.1, density 1e-5) on two damped
       slide joints (damping 0.5, armature 0.04): its motion is set by the damping.
     - Motors gear 1, ctrlrange [-3, 3] N m; timestep 0.01 s, Euler, gravity off, margin 0.002;
       frame_skip 5 (in the task).
     Goal markers are mocap bodies (no dofs, no contacts): visual only. -->
<mujoco model="pusher2d">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 0" integrator="Euler" iterations="20"/>

  <default>
    <joint type="hinge" axis="0 0 1" damping="1" armature="0.04"/>
    <geom friction=".8 .1 .1" density="300" margin="0.002" condim="1" contype="1" conaffinity="1"
          rgba="0.3 0.5 0.8 1"/>
    <motor gear="1" ctrlrange="-3 3"/>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0.5 -0.2" contype="0" conaffinity="0"
          rgba="0.85 0.85 0.85 1"/>
    <!-- the palm: contype 2 meets the puck's conaffinity bit 2, never the arm's -->
    <geom name="palm" type="capsule" fromto="0 0 -0.1 0 0 0.1" size="0.12" contype="2" conaffinity="0"
          rgba="0.3 0.7 0.3 1"/>

    <body name="proximal_1" pos="0 0 -0.075" euler="0 0 0.785">
      <joint name="proximal_j_1" range="-2.5 2.5"/>
      <geom name="proximal_1" type="capsule" fromto="0 0 0 0.4 0 0" size="0.06"/>
      <body name="distal_1" pos="0.4 0 0" euler="0 0 -0.785">
        <joint name="distal_j_1" range="-2.3213 2.3"/>
        <geom name="distal_1" type="capsule" fromto="0 0 0 0.4 0 0" size="0.06"/>
        <body name="distal_2" pos="0.4 0 0" euler="0 0 -1.57">
          <joint name="distal_j_2" range="-2.3213 2.3"/>
          <geom name="distal_2" type="capsule" fromto="0 0 0 0.4 0 0" size="0.06"/>
          <body name="distal_4" pos="0.4 0 0">
            <site name="hand" pos="0.15 0 0" size="0.01" rgba="0.9 0.2 0.2 1"/>
            <geom name="gripper_base" type="capsule" fromto="0 -0.2 0 0 0.2 0" size="0.04" rgba="0.8 0.4 0.2 1"/>
            <geom name="finger_right" type="capsule" fromto="0 -0.2 0 0.2 -0.2 0" size="0.04" rgba="0.8 0.4 0.2 1"/>
            <geom name="finger_left" type="capsule" fromto="0 0.2 0 0.2 0.2 0" size="0.04" rgba="0.8 0.4 0.2 1"/>
          </body>
        </body>
      </body>
    </body>

    <body name="puck" pos="0 0 -0.1">
      <joint name="puck_x" type="slide" axis="1 0 0" damping="0.5" armature="0.04"/>
      <joint name="puck_y" type="slide" axis="0 1 0" damping="0.5" armature="0.04"/>
      <geom name="puck" type="cylinder" size="0.1 0.1" density="0.00001" conaffinity="3" rgba="0.9 0.2 0.2 1"/>
    </body>

    <body name="goal" mocap="true" pos="-0.5 0 -0.195">
      <geom name="goal" type="cylinder" size="0.1 0.002" contype="0" conaffinity="0" density="0"
            rgba="0.2 0.9 0.2 0.5"/>
    </body>
    <body name="hand_goal" mocap="true" pos="-0.5 0 -0.19">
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
