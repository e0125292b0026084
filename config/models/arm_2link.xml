<!-- MJCF twin of the closed-form plant arm_2link (src/tdc_plant_sim/arm_2link.py) with the
     parameters of config/arm_2link.yaml, for cross-checks: the same M(θ) and bias forces
     V(θ, θ̇) + G(θ) (test/test_arm_2link.py).
     Vertical x–z plane, gravity −z. Hinge axes are −y so that a positive angle lifts the link
     (θ₁ from the horizontal, θ₂ relative to link 1, as in arm_2link). Uniform links:
     link 1 m₁ = 2 kg, l₁ = 0.5 m; link 2 m₂ = 1 kg, l₂ = 0.4 m; centre at l/2, inertia
     about the centre m·l²/12 about the hinge axis (the axial inertia does not enter planar
     motion). The payload is a point mass at the tip of link 2 (0 kg; set at run time). -->
<mujoco model="arm_2link">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.0005" gravity="0 0 -9.80665" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="joint1" type="hinge" axis="0 -1 0" damping="1.0" frictionloss="1.0"/>
      <inertial pos="0.25 0 0" mass="2.0" diaginertia="0.0001 0.041666666666666664 0.041666666666666664"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.02"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="joint2" type="hinge" axis="0 -1 0" damping="0.5" frictionloss="0.5"/>
        <inertial pos="0.2 0 0" mass="1.0" diaginertia="0.0001 0.013333333333333334 0.013333333333333334"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.015"/>
        <body name="payload" pos="0.4 0 0">
          <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="joint1" joint="joint1" gear="1"/>
    <motor name="joint2" joint="joint2" gear="1"/>
  </actuator>
</mujoco>
