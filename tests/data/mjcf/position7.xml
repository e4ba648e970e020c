<mujoco model="position7">
  <!-- 7-joint redundant arm, position actuators (kp, kv). Written for tdsmc's test corpus in the style of the MuJoCo Menagerie arms; made-up parameters (scripts/make_mjcf_arms.py). BSD-3-Clause, tdsmc developers. -->
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicit" timestep="0.002"/>

  <default>
    <default class="arm">
      <joint armature="0.1" damping="1" frictionloss="0.1" axis="0 0 1" range="-2.8973 2.8973"/>
      <position kp="4500" kv="450" forcerange="-87 87"/>
      <default class="wrist">
        <joint armature="0.05" actuatorfrcrange="-12 12"/>
        <position kp="2000" kv="200"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="arm">
      <inertial mass="4" pos="0 0 0.05" diaginertia="0.01 0.01 0.008"/>
      <geom class="visual" type="cylinder" size="0.06 0.05" pos="0 0 0.05"/>
      <body name="link1" pos="0 0 0.333">
        <inertial mass="4.97" pos="0.004 0.002 -0.048" fullinertia="0.0318494 0.0316509 0.0121266 0 0 0.00197889"/>
        <joint name="joint1"/>
        <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.004 0.002 -0.048"/>
        <body name="link2" pos="0 0 0" quat="0.707107 -0.707107 0 0">
          <inertial mass="0.65" pos="-0.003 -0.029 0.003" fullinertia="0.00233483 0.00145684 0.00270833 0.000683695 0 0"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 -0.003 -0.029 0.003"/>
          <body name="link3" pos="0 -0.316 0" quat="0.707107 0.707107 0 0">
            <inertial mass="3.23" pos="0.027 0.039 -0.067" fullinertia="0.0150674 0.015312 0.00644259 0.000515317 -0.00245921 0.0019439"/>
            <joint name="joint3"/>
            <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.027 0.039 -0.067"/>
            <body name="link4" pos="0.0825 0 0" quat="0.707107 0.707107 0 0">
              <inertial mass="3.59" pos="-0.053 0.104 0.027" fullinertia="0.01564 0.00964595 0.01564 0.00378559 0.00183131 -0.00378559"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 -0.053 0.104 0.027"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.707107 -0.707107 0 0" childclass="wrist">
                <inertial mass="1.23" pos="-0.012 0.041 -0.038" fullinertia="0.00460561 0.00475428 0.0014641 -1.60716e-05 -0.000703602 -7.5193e-05"/>
                <joint name="joint5"/>
                <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 -0.012 0.041 -0.038"/>
                <body name="link6" pos="0 0 0" quat="0.707107 0.707107 0 0" childclass="wrist">
                  <inertial mass="1.67" pos="0.06 -0.014 -0.011" fullinertia="0.00136383 0.00268592 0.00268592 0 0 5.78909e-20"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.06 -0.014 -0.011"/>
                  <body name="link7" pos="0.088 0 0" quat="0.707107 0.707107 0 0" childclass="wrist">
                    <inertial mass="0.74" pos="0.011 -0.004 0.062" fullinertia="0.00128267 0.00128267 0.000789333 0 0 0"/>
                    <joint name="joint7"/>
                    <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.011 -0.004 0.062"/>
                    <site name="attachment_site" pos="0 0 0.107"/>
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
    <position class="arm" name="actuator1" joint="joint1" ctrlrange="-2.8973 2.8973"/>
    <position class="arm" name="actuator2" joint="joint2" ctrlrange="-1.7628 1.7628"/>
    <position class="arm" name="actuator3" joint="joint3" ctrlrange="-2.8973 2.8973"/>
    <position class="arm" name="actuator4" joint="joint4" ctrlrange="-3.0718 -0.0698"/>
    <position class="wrist" name="actuator5" joint="joint5" ctrlrange="-2.8973 2.8973"/>
    <position class="wrist" name="actuator6" joint="joint6" ctrlrange="-0.0175 3.7525"/>
    <position class="wrist" name="actuator7" joint="joint7" ctrlrange="-2.8973 2.8973"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 -0.785 0 -2.356 0 1.571 0.785" ctrl="0 -0.785 0 -2.356 0 1.571 0.785"/>
  </keyframe>
</mujoco>
