<!-- arm6: a 6-DOF serial arm written for tdc_control (no third-party model file), sized as a
     small industrial arm of the ~5 kg payload class: reach ≈ 0.8 m, ≈ 15 kg of links.
     Anthropomorphic with a spherical wrist: j1 base yaw (z), j2 shoulder pitch, j3 elbow
     pitch, j4 forearm roll, j5 wrist pitch, j6 flange roll. At q = 0 the upper arm is
     vertical and the forearm horizontal (+x), so gravity loads j2, j3 and j5.
     Link inertias are those of solid rods/blocks of the stated masses. Each joint has the
     reflected rotor inertia of a geared servo (armature: J_rotor·N², N ≈ 100), viscous
     damping and Coulomb friction (frictionloss) of harmonic/cycloidal gearboxes.
     The payload is the body "payload" at the flange (1 kg tool nominal; 0–5 kg at run time
     through mujoco.payload_mass). Contacts are off: the plant is the arm's dynamics. -->
<mujoco model="arm6">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.0005" gravity="0 0 -9.80665" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.85 0.55 0.1 1"/>
    <joint type="hinge" limited="true"/>
  </default>
  <worldbody>
    <geom name="base" type="cylinder" pos="0 0 0.1" size="0.08 0.1" rgba="0.3 0.3 0.3 1"/>
    <body name="link1" pos="0 0 0.2">
      <joint name="joint1" axis="0 0 1" range="-2.967 2.967"
             armature="0.30" damping="3.0" frictionloss="2.0"/>
      <inertial pos="0 0 0.1" mass="4.0" diaginertia="0.030 0.030 0.020"/>
      <geom type="cylinder" pos="0 0 0.1" size="0.07 0.1"/>
      <body name="link2" pos="0.05 0 0.2">
        <joint name="joint2" axis="0 1 0" range="-1.920 1.920"
               armature="0.30" damping="3.0" frictionloss="2.5"/>
        <inertial pos="0 0 0.175" mass="5.0" diaginertia="0.054 0.054 0.008"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.35" size="0.055"/>
        <body name="link3" pos="0 0 0.35">
          <joint name="joint3" axis="0 1 0" range="-2.094 2.618"
                 armature="0.15" damping="2.0" frictionloss="1.5"/>
          <inertial pos="0.15 0 0" mass="3.0" diaginertia="0.005 0.033 0.033"/>
          <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.045"/>
          <body name="link4" pos="0.25 0 0">
            <joint name="joint4" axis="1 0 0" range="-3.316 3.316"
                   armature="0.05" damping="0.6" frictionloss="0.6"/>
            <inertial pos="0.05 0 0" mass="1.2" diaginertia="0.0015 0.0020 0.0020"/>
            <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.04"/>
            <body name="link5" pos="0.1 0 0">
              <joint name="joint5" axis="0 1 0" range="-2.094 2.094"
                     armature="0.05" damping="0.6" frictionloss="0.6"/>
              <inertial pos="0.03 0 0" mass="0.8" diaginertia="0.0008 0.0010 0.0010"/>
              <geom type="capsule" fromto="0 0 0 0.06 0 0" size="0.035"/>
              <body name="link6" pos="0.06 0 0">
                <joint name="joint6" axis="1 0 0" range="-6.283 6.283"
                       armature="0.03" damping="0.3" frictionloss="0.3"/>
                <inertial pos="0.01 0 0" mass="0.3" diaginertia="0.0002 0.0002 0.0002"/>
                <geom type="cylinder" fromto="0 0 0 0.02 0 0" size="0.04"/>
                <body name="payload" pos="0.06 0 0">
                  <!-- a 1 kg tool, a 0.1 m block: I = m·a²/6 about each axis -->
                  <inertial pos="0 0 0" mass="1.0" diaginertia="0.0017 0.0017 0.0017"/>
                  <geom type="box" size="0.05 0.05 0.05" rgba="0.2 0.5 0.8 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="joint1" joint="joint1" gear="1"/>
    <motor name="joint2" joint="joint2" gear="1"/>
    <motor name="joint3" joint="joint3" gear="1"/>
    <motor name="joint4" joint="joint4" gear="1"/>
    <motor name="joint5" joint="joint5" gear="1"/>
    <motor name="joint6" joint="joint6" gear="1"/>
  </actuator>
</mujoco>
