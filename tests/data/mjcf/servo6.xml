<mujoco model="servo6">
  <!-- 6-joint shoulder-elbow-wrist arm, affine servo actuators. Written for tdsmc's test corpus in the style of the MuJoCo Menagerie arms; made-up parameters (scripts/make_mjcf_arms.py). BSD-3-Clause, tdsmc developers. -->
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>

  <default>
    <default class="arm">
      <joint axis="0 1 0" range="-6.28319 6.28319" armature="0.1" damping="1"/>
      <general gaintype="fixed" biastype="affine" ctrlrange="-6.2831 6.2831" gainprm="2000" biasprm="0 -2000 -400" forcerange="-150 150"/>
      <default class="size3">
        <default class="size3_limited">
          <joint range="-3.1415 3.1415"/>
          <general ctrlrange="-3.1415 3.1415"/>
        </default>
      </default>
      <default class="size1">
        <joint armature="0.02" damping="0.2"/>
        <general gainprm="500" biasprm="0 -500 -100" forcerange="-28 28"/>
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
      <body name="shoulder_link" pos="0 0 0.163" childclass="size3">
        <inertial mass="3.7" pos="0 0 0" fullinertia="0.0113775 0.0113775 0.00888 0 0 0"/>
        <joint name="shoulder_pan" axis="0 0 1"/>
        <geom class="visual" type="sphere" size="0.05"/>
        <body name="upper_arm_link" pos="0 0.138 0" quat="0.707107 0 0.707107 0" childclass="size3">
          <inertial mass="8.39" pos="0 0 0.2125" fullinertia="0.150041 0.150041 0.0169198 4.60154e-18 0 0"/>
          <joint name="shoulder_lift" range="-3.1415 0"/>
          <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.2125"/>
          <body name="forearm_link" pos="0 -0.131 0.425" childclass="size3_limited">
            <inertial mass="2.28" pos="0 0 0.196" fullinertia="0.0313694 0.0313694 0.00421713 0.000569565 -0.00397359 0.00397359"/>
            <joint name="elbow"/>
            <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.196"/>
            <body name="wrist_1_link" pos="0 0 0.392" quat="0.707107 0 0.707107 0" childclass="size1">
              <inertial mass="1.22" pos="0 0.127 0" fullinertia="0.00132167 0.000996333 0.00132167 0 0 0"/>
              <joint name="wrist_1"/>
              <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0.127 0"/>
              <body name="wrist_2_link" pos="0 0.127 0" childclass="size1">
                <inertial mass="1.22" pos="0 0 0.1" fullinertia="0.00132167 0.00132167 0.000996333 0 0 0"/>
                <joint name="wrist_2" axis="0 0 1"/>
                <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.1"/>
                <body name="wrist_3_link" pos="0 0 0.1" childclass="size1">
                  <inertial mass="0.19" pos="0 0.077 0" fullinertia="7.125e-05 0.000114 7.125e-05 0 3.94069e-21 0"/>
                  <joint name="wrist_3"/>
                  <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0.077 0"/>
                  <site name="attachment_site" pos="0 0.1 0" quat="-1 1 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general class="size3" name="shoulder_pan" joint="shoulder_pan"/>
    <general class="size3" name="shoulder_lift" joint="shoulder_lift"/>
    <general class="size3_limited" name="elbow" joint="elbow"/>
    <general class="size1" name="wrist_1" joint="wrist_1"/>
    <general class="size1" name="wrist_2" joint="wrist_2"/>
    <general class="size1" name="wrist_3" joint="wrist_3"/>
  </actuator>

  <sensor>
    <jointpos name="elbow_pos" joint="elbow"/>
    <actuatorfrc name="elbow_torque" actuator="elbow"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 -1.5708 1.5708 -1.5708 -1.5708 0" ctrl="0 -1.5708 1.5708 -1.5708 -1.5708 0"/>
  </keyframe>
</mujoco>
