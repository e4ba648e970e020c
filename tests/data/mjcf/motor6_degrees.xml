<mujoco model="motor6_degrees">
  <!-- 6-joint industrial arm, geared motor actuators, angles in degrees, diaginertia + quat. Written for tdsmc's test corpus in the style of the MuJoCo Menagerie arms; made-up parameters (scripts/make_mjcf_arms.py). BSD-3-Clause, tdsmc developers. -->
  <compiler angle="degree" autolimits="true"/>
  <option integrator="RK4" timestep="0.001" gravity="0 0 -9.80665"/>

  <default>
    <default class="arm">
      <joint axis="0 0 1" armature="0.3" damping="5" range="-170 170"/>
      <motor ctrlrange="-1 1" gear="200"/>
      <default class="wrist">
        <joint armature="0.05" damping="0.5" range="-270 270"/>
        <motor gear="40"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="arm">
      <inertial mass="20" pos="0 0 0.05" diaginertia="0.01 0.01 0.008"/>
      <geom class="visual" type="cylinder" size="0.06 0.05" pos="0 0 0.05"/>
      <body name="link1" pos="0 0 0.2">
        <inertial mass="12" pos="0.02 0 0.1" quat="0.0705929 0.0705929 -0.703574 -0.703574" diaginertia="0.1025 0.1025 0.125"/>
        <joint name="a1"/>
        <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.02 0 0.1"/>
        <body name="link2" pos="0.05 0 0.15" quat="0.707107 0.707107 0 0">
          <inertial mass="9" pos="0.25 0 0.05" quat="0.870416 0.486582 0.0654039 -0.0365622" diaginertia="0.0294 0.241575 0.241575"/>
          <joint name="a2" range="-10 170"/>
          <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.25 0 0.05"/>
          <body name="link3" pos="0.5 0 0">
            <inertial mass="5" pos="0.08 0.05 0" quat="0 0 0.149438 0.988771" diaginertia="0.0226667 0.0226667 0.0333333"/>
            <joint name="a3" range="-150 50"/>
            <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.08 0.05 0"/>
            <body name="link4" pos="0.1 0.35 0" quat="0.707107 -0.707107 0 0" childclass="wrist">
              <inertial mass="2.5" pos="0 0 -0.08" quat="0.707107 0 0.707107 -0" diaginertia="0.003375 0.0147083 0.0147083"/>
              <joint name="a4"/>
              <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 -0.08"/>
              <body name="link5" pos="0 0 0" quat="0.707107 0.707107 0 0" childclass="wrist">
                <inertial mass="1.2" pos="0 0.01 0" quat="0.707107 0 0 -0.707107" diaginertia="0.00128 0.00164 0.00164"/>
                <joint name="a5" range="-120 120"/>
                <geom class="visual" type="sphere" size="0.05"/>
                <body name="link6" pos="0 0.09 0" quat="0.707107 -0.707107 0 0" childclass="wrist">
                  <inertial mass="0.3" pos="0 0 0.01" quat="1 0 0 0" diaginertia="0.000145 0.000145 0.000245"/>
                  <joint name="a6"/>
                  <geom class="visual" type="sphere" size="0.05"/>
                  <site name="flange" pos="0 0 0.03"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor class="arm" name="a1" joint="a1"/>
    <motor class="arm" name="a2" joint="a2" ctrlrange="-1.2 1.2"/>
    <motor class="arm" name="a3" joint="a3" ctrlrange="-0.8 0.8"/>
    <motor class="wrist" name="a4" joint="a4"/>
    <motor class="wrist" name="a5" joint="a5"/>
    <motor class="wrist" name="a6" joint="a6" ctrlrange="-0.5 0.5"/>
  </actuator>
</mujoco>
