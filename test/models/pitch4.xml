<!-- pitch4: a 4-DOF arm written for tdc_control's loop-analysis tests, built like the
     shoulder-elbow-wrist of a UR-style industrial arm: base yaw (z) and three parallel pitch
     joints (y), so shoulder, elbow and wrist pitch are always aligned and strongly coupled,
     most when the arm is stretched out horizontally (q = 0). Armature (geared drives) and
     viscous damping on every joint; no Coulomb friction (left out by the linear analysis).
     RK4 at 0.1 ms. Payload: body "payload" at the flange. -->
<mujoco model="pitch4">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.0001" gravity="0 0 -9.80665" integrator="RK4">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.3 0.5 0.8 1"/>
    <joint type="hinge" limited="true"/>
  </default>
  <worldbody>
    <body name="base" pos="0 0 0.1">
      <joint name="yaw" axis="0 0 1" range="-3.14 3.14" armature="0.5" damping="3.0"/>
      <inertial pos="0 0 0.05" mass="3.7" diaginertia="0.010 0.010 0.007"/>
      <geom type="cylinder" fromto="0 0 0 0 0 0.1" size="0.06"/>
      <body name="upper_arm" pos="0 0.1 0.1">
        <joint name="shoulder" axis="0 1 0" range="-3.14 3.14" armature="0.5" damping="3.0"/>
        <inertial pos="0.21 0 0" mass="8.4" diaginertia="0.015 0.13 0.13"/>
        <geom type="capsule" fromto="0 0 0 0.425 0 0" size="0.06"/>
        <body name="forearm" pos="0.425 -0.1 0">
          <joint name="elbow" axis="0 1 0" range="-3.14 3.14" armature="0.3" damping="2.0"/>
          <inertial pos="0.19 0 0" mass="2.3" diaginertia="0.004 0.03 0.03"/>
          <geom type="capsule" fromto="0 0 0 0.39 0 0" size="0.045"/>
          <body name="wrist" pos="0.39 0.1 0">
            <joint name="wrist" axis="0 1 0" range="-3.14 3.14" armature="0.08" damping="0.6"/>
            <inertial pos="0.05 0 0" mass="1.2" diaginertia="0.002 0.002 0.002"/>
            <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.04"/>
            <body name="payload" pos="0.15 0 0">
              <inertial pos="0 0 0" mass="1.0" diaginertia="0.002 0.002 0.002"/>
              <geom type="box" size="0.04 0.04 0.04"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="yaw" joint="yaw" gear="1"/>
    <motor name="shoulder" joint="shoulder" gear="1"/>
    <motor name="elbow" joint="elbow" gear="1"/>
    <motor name="wrist" joint="wrist" gear="1"/>
  </actuator>
</mujoco>
