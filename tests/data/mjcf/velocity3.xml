<mujoco model="velocity3">
  <!-- 3-joint vertical arm, velocity actuators with forcerange, own gravity and timestep. Written for tdsmc's test corpus in the style of the MuJoCo Menagerie arms; made-up parameters (scripts/make_mjcf_arms.py). BSD-3-Clause, tdsmc developers. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.80665"/>

  <default>
    <default class="arm">
      <joint axis="0 1 0" armature="0.08" damping="0.3" range="-2.8 2.8"/>
      <velocity kv="40" forcerange="-60 60" ctrlrange="-3 3"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="arm">
      <inertial mass="6" pos="0 0 0.05" diaginertia="0.01 0.01 0.008"/>
      <geom class="visual" type="cylinder" size="0.06 0.05" pos="0 0 0.05"/>
      <body name="yaw" pos="0 0 0.1">
        <inertial mass="2.5" pos="0 0 0.05" fullinertia="0.00708333 0.00712609 0.00812391 0 0 -0.000210935"/>
        <joint name="base_yaw" axis="0 0 1" actuatorfrcrange="-30 30"/>
        <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.05"/>
        <body name="boom" pos="0 0 0.12">
          <inertial mass="3" pos="0 0 0.22" fullinertia="0.0545 0.0545 0.0032 1.74624e-18 0 0"/>
          <joint name="boom_pitch" range="-1.6 1.6"/>
          <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.22"/>
          <body name="stick" pos="0 0 0.45">
            <inertial mass="1.4" pos="0 0 0.18" fullinertia="0.0172667 0.0158321 0.00227458 0 0 0.0046376"/>
            <joint name="stick_pitch" range="-0.5 2.6"/>
            <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.18"/>
            <site name="tip" pos="0 0 0.4"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity class="arm" name="base_yaw" joint="base_yaw"/>
    <velocity class="arm" name="boom_pitch" joint="boom_pitch"/>
    <velocity class="arm" name="stick_pitch" joint="stick_pitch" forcerange="-35 35"/>
  </actuator>
</mujoco>
