<!-- cobot7: a 7-DOF collaborative arm written for tdc_control's loop-analysis tests, sized and
     built like the manufacturers' models of the ~14 kg-payload class (alternating roll/pitch
     axes, z y z y z y z). At q = 0 the arm stands straight up, so the axes of joints 1, 3, 5
     and 7 are collinear: the joints are strongly coupled there (M₁₃, M₁₅, M₃₅ close to the
     diagonal). Each joint has the reflected rotor inertia of a geared drive (armature) and
     viscous damping; no Coulomb friction (frictionloss), which the linear analysis leaves
     out and which would only damp the loop. RK4 at 0.1 ms resolves the continuous arm (the
     transport latency of a test is a whole number of these steps). Payload: body "payload".
-->
<mujoco model="cobot7">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.0001" gravity="0 0 -9.80665" integrator="RK4">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.8 0.8 0.8 1"/>
    <joint type="hinge" limited="true"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 0.15">
      <joint name="joint1" axis="0 0 1" range="-2.96 2.96" armature="0.40" damping="2.0"/>
      <inertial pos="0 -0.03 0.12" mass="4.0" diaginertia="0.10 0.09 0.02"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.06"/>
      <body name="link2" pos="0 0 0.2">
        <joint name="joint2" axis="0 1 0" range="-2.09 2.09" armature="0.40" damping="2.0"/>
        <inertial pos="0 0.03 0.21" mass="4.0" diaginertia="0.05 0.05 0.01"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.06"/>
        <body name="link3" pos="0 0 0.2">
          <joint name="joint3" axis="0 0 1" range="-2.96 2.96" armature="0.25" damping="1.5"/>
          <inertial pos="0 0.03 0.13" mass="3.0" diaginertia="0.08 0.075 0.01"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.055"/>
          <body name="link4" pos="0 0 0.2">
            <joint name="joint4" axis="0 1 0" range="-2.09 2.09" armature="0.25" damping="1.5"/>
            <inertial pos="0 0.07 0.13" mass="2.7" diaginertia="0.03 0.01 0.03"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.05"/>
            <body name="link5" pos="0 0 0.2">
              <joint name="joint5" axis="0 0 1" range="-2.96 2.96" armature="0.10" damping="0.8"/>
              <inertial pos="0 0.0 0.1" mass="1.7" diaginertia="0.02 0.018 0.005"/>
              <geom type="capsule" fromto="0 0 0 0 0 0.19" size="0.045"/>
              <body name="link6" pos="0 0 0.19">
                <joint name="joint6" axis="0 1 0" range="-2.09 2.09" armature="0.10"
                       damping="0.8"/>
                <inertial pos="0 0.0 0.0" mass="1.8" diaginertia="0.005 0.0036 0.0047"/>
                <geom type="sphere" size="0.05"/>
                <body name="link7" pos="0 0 0.08">
                  <joint name="joint7" axis="0 0 1" range="-3.05 3.05" armature="0.05"
                         damping="0.4"/>
                  <inertial pos="0 0 0.02" mass="0.3" diaginertia="0.001 0.001 0.001"/>
                  <geom type="cylinder" fromto="0 0 0 0 0 0.04" size="0.04"/>
                  <body name="payload" pos="0 0 0.1">
                    <inertial pos="0 0 0" mass="2.0" diaginertia="0.004 0.004 0.004"/>
                    <geom type="box" size="0.05 0.05 0.05"/>
                  </body>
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
    <motor name="joint7" joint="joint7" gear="1"/>
  </actuator>
</mujoco>
