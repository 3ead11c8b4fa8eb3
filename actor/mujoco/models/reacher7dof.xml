<!-- reacher7dof: a 7-DoF PR2-like right arm reaching in free space (TDM's 7-DoF reacher).
     Written for tdm from the kinematic and inertial facts in docs/reference.md §5.4 and §5.8:
     base at (0, -0.6, 0); shoulder pan (z), shoulder lift (y), upper-arm roll (x), 0.4 m upper arm,
     elbow flex (y), forearm roll (x), 0.321 m to the wrist flex (y), wrist roll (x), end effector
     body tips_arm 0.1 m beyond the wrist. Capsules at density 300 kg/m^3, armature 0.04,
     damping 1, 1, 0.1, 0.1, 0.1, 0.1, 0.1 N m s/rad, gravity off, Euler at 0.01 s, motors with
     gear 1 and ctrlrange [-2, 2] N m. No contacts: the arm passes through itself.
     tips_arm's only geom is a sphere centred on its frame origin, so the body frame origin
     (xpos) and its subtree centre of mass coincide; the task reads xpos. -->
<mujoco model="reacher7dof">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>
  <option timestep="0.01" gravity="0 0 0" integrator="Euler">
    <flag contact="disable"/>
  </option>

  <default>
    <joint type="hinge" armature="0.04" damping="0.1"/>
    <geom type="capsule" density="300" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>
    <motor gear="1" ctrlrange="-2 2"/>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.6" rgba="0.85 0.85 0.85 1"/>

    <body name="shoulder_pan_link" pos="0 -0.6 0">
      <joint name="shoulder_pan" axis="0 0 1" range="-2.2854 1.714602" damping="1"/>
      <geom name="shoulder_pan" type="sphere" size="0.18" rgba="0.5 0.5 0.55 1"/>

      <body name="shoulder_lift_link" pos="0.1 0 0">
        <joint name="shoulder_lift" axis="0 1 0" range="-0.5236 1.3963" damping="1"/>
        <geom name="shoulder_lift" fromto="0 0 -0.1 0 0 0.1" size="0.1"/>

        <body name="upper_arm_roll_link" pos="0 0 0">
          <joint name="upper_arm_roll" axis="1 0 0" range="-1.5 1.7"/>
          <geom name="upper_arm_roll" type="sphere" size="0.041"/>
          <geom name="upper_arm" fromto="0 0 0 0.4 0 0" size="0.06" rgba="0.3 0.5 0.8 1"/>

          <body name="elbow_flex_link" pos="0.4 0 0">
            <joint name="elbow_flex" axis="0 1 0" range="-2.3213 0"/>
            <geom name="elbow_flex" fromto="0 -0.02 0 0 0.02 0" size="0.06"/>

            <body name="forearm_roll_link" pos="0 0 0">
              <joint name="forearm_roll" axis="1 0 0" range="-1.5 1.5"/>
              <geom name="forearm_roll" type="sphere" size="0.041"/>
              <geom name="forearm" fromto="0 0 0 0.291 0 0" size="0.05" rgba="0.3 0.5 0.8 1"/>

              <body name="wrist_flex_link" pos="0.321 0 0">
                <joint name="wrist_flex" axis="0 1 0" range="-1.094 0"/>
                <geom name="wrist_flex" type="sphere" size="0.016"/>

                <body name="wrist_roll_link" pos="0 0 0">
                  <joint name="wrist_roll" axis="1 0 0" range="-1.5 1.5"/>
                  <geom name="palm" fromto="0 0 0 0.07 0 0" size="0.03"/>
                  <geom name="finger_l" fromto="0.05 0.03 0 0.1 0.03 0" size="0.012"/>
                  <geom name="finger_r" fromto="0.05 -0.03 0 0.1 -0.03 0" size="0.012"/>

                  <body name="tips_arm" pos="0.1 0 0">
                    <geom name="tips_arm" type="sphere" size="0.02" rgba="0.9 0.6 0.1 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- visual-only goal marker: a massless mocap body (no dofs, no contacts) -->
    <body name="goal" mocap="true" pos="0 0 0">
      <geom name="goal" type="sphere" size="0.03" rgba="0.9 0.2 0.2 0.6" density="0"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder_pan" joint="shoulder_pan"/>
    <motor name="shoulder_lift" joint="shoulder_lift"/>
    <motor name="upper_arm_roll" joint="upper_arm_roll"/>
    <motor name="elbow_flex" joint="elbow_flex"/>
    <motor name="forearm_roll" joint="forearm_roll"/>
    <motor name="wrist_flex" joint="wrist_flex"/>
    <motor name="wrist_roll" joint="wrist_roll"/>
  </actuator>
</mujoco>
