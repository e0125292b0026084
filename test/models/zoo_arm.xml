<!-- A model-zoo style arm for the tests (written for this package): a 2 ms timestep,
     position servos (<position> and an equivalent <general>) on the arm joints, a gripper
     whose right finger is tied to the left one by a joint equality (what MuJoCo makes of a
     URDF <mimic>), a servo on the left finger, explicit inertials and no meshes. -->
<mujoco model="zoo_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <worldbody>
    <body name="base" pos="0 0 0.5">
      <body name="link1">
        <joint name="shoulder" axis="0 1 0" range="-3 3" damping="0.5"/>
        <inertial pos="0.2 0 0" mass="2" diaginertia="0.01 0.03 0.03"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" contype="0" conaffinity="0"/>
        <body name="link2" pos="0.4 0 0">
          <joint name="elbow" axis="0 1 0" range="-2.5 2.5" damping="0.3"/>
          <inertial pos="0.15 0 0" mass="1" diaginertia="0.005 0.01 0.01"/>
          <body name="hand" pos="0.3 0 0">
            <inertial pos="0 0 0" mass="0.3" diaginertia="0.001 0.001 0.001"/>
            <body name="finger_left" pos="0 0.02 0">
              <joint name="finger_left" type="slide" axis="0 1 0" range="-0.01 0.04" ref="0.02"/>
              <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
            </body>
            <body name="finger_right" pos="0 -0.02 0">
              <joint name="finger_right" type="slide" axis="0 -1 0" range="-0.01 0.04" ref="0.02"/>
              <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint joint1="finger_right" joint2="finger_left"/>
  </equality>
  <actuator>
    <position name="shoulder_servo" joint="shoulder" kp="300" kv="20" forcerange="-60 60"/>
    <general name="elbow_servo" joint="elbow" gaintype="fixed" biastype="affine"
             gainprm="200" biasprm="0 -200 -10" forcerange="-30 30"/>
    <position name="gripper" joint="finger_left" kp="50" kv="2" ctrlrange="-0.01 0.04"/>
  </actuator>
</mujoco>
