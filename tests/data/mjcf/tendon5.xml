<mujoco model="tendon5">
  <!-- 5-joint arm with a coupling tendon, an equality constraint, joint springs and gravity compensation. Written for tdsmc's test corpus in the style of the MuJoCo Menagerie arms; made-up parameters (scripts/make_mjcf_arms.py). BSD-3-Clause, tdsmc developers. -->
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>

  <default>
    <default class="arm">
      <joint axis="0 1 0" armature="0.02" damping="0.5" range="-2.6 2.6"/>
      <position kp="300" kv="30" forcerange="-40 40"/>
      <default class="small">
        <joint armature="0.005" damping="0.1"/>
        <position kp="50" kv="5" forcerange="-8 8"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="arm">
      <inertial mass="1.5" pos="0 0 0.05" diaginertia="0.01 0.01 0.008"/>
      <geom class="visual" type="cylinder" size="0.06 0.05" pos="0 0 0.05"/>
      <body name="waist" pos="0 0 0.08" gravcomp="1">
        <inertial mass="1.1" pos="0 0 0.03" fullinertia="0.00150333 0.00153215 0.00180451 0 0 -9.3166e-05"/>
        <joint name="waist" axis="0 0 1"/>
        <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.03"/>
        <body name="upper_arm" pos="0 0 0.04" gravcomp="1">
          <inertial mass="1.5" pos="0.01 0 0.15" fullinertia="0.0134125 0.0134125 0.001225 -8.63519e-19 0 0"/>
          <joint name="shoulder" range="-1.9 1.9" stiffness="2" springref="0.2"/>
          <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.01 0 0.15"/>
          <body name="forearm" pos="0.05 0 0.3">
            <inertial mass="0.9" pos="0.13 0 0" fullinertia="0.00054 0.00615 0.00615 0 0 8.80146e-20"/>
            <joint name="elbow" range="-2.2 1.6"/>
            <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.13 0 0"/>
            <body name="wrist" pos="0.28 0 0" childclass="small">
              <inertial mass="0.4" pos="0.04 0 0" fullinertia="0.000166667 0.000296667 0.000296667 0 0 0"/>
              <joint name="wrist_angle" range="-1.8 2.1"/>
              <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.04 0 0"/>
              <body name="gripper_link" pos="0.07 0 0" childclass="small">
                <inertial mass="0.3" pos="0.03 0 0" fullinertia="0.000211492 0.00013 0.000238508 0 2.10368e-05 0"/>
                <joint name="wrist_rotate" axis="1 0 0"/>
                <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.03 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position class="arm" name="waist" joint="waist" ctrlrange="-2.6 2.6"/>
    <position class="arm" name="shoulder" joint="shoulder" ctrlrange="-1.9 1.9"/>
    <position class="arm" name="elbow" joint="elbow" ctrlrange="-2.2 1.6"/>
    <position class="small" name="wrist_angle" joint="wrist_angle" ctrlrange="-1.8 2.1"/>
    <position class="small" name="wrist_rotate" joint="wrist_rotate" ctrlrange="-2.6 2.6"/>
  </actuator>

  <tendon>
    <fixed name="elbow_wrist" stiffness="5" damping="0.2">
      <joint joint="elbow" coef="1"/>
      <joint joint="wrist_angle" coef="-0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="wrist_follows_elbow" joint1="wrist_rotate" joint2="waist" polycoef="0 0.3 0 0 0"/>
  </equality>

  <sensor>
    <tendonpos name="coupling" tendon="elbow_wrist"/>
  </sensor>
</mujoco>
