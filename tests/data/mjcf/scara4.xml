<mujoco model="scara4">
  <!-- 4-joint SCARA with a prismatic (slide) joint, general actuators with gain and forcerange. Written for tdsmc's test corpus in the style of the MuJoCo Menagerie arms; made-up parameters (scripts/make_mjcf_arms.py). BSD-3-Clause, tdsmc developers. -->
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>

  <default>
    <default class="arm">
      <joint axis="0 0 1" armature="0.05" damping="2"/>
      <general gaintype="fixed" biastype="affine" gainprm="800" biasprm="0 -800 -80"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="arm">
      <inertial mass="15" pos="0 0 0.05" diaginertia="0.01 0.01 0.008"/>
      <geom class="visual" type="cylinder" size="0.06 0.05" pos="0 0 0.05"/>
      <body name="arm1" pos="0 0 0.35">
        <inertial mass="6" pos="0.2 0 0" fullinertia="0.0131374 0.105313 0.10845 -0.00934243 0 0"/>
        <joint name="j1" range="-2.5 2.5" actuatorfrcrange="-80 80"/>
        <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.2 0 0"/>
        <body name="arm2" pos="0.4 0 0">
          <inertial mass="3.5" pos="0.15 0 0" fullinertia="0.00478333 0.0376373 0.0386044 0 0 -0.000204445"/>
          <joint name="j2" range="-2.6 2.6" actuatorfrcrange="-40 40"/>
          <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.15 0 0"/>
          <body name="quill" pos="0.35 0 0">
            <inertial mass="1.2" pos="0 0 -0.1" fullinertia="0.00916 0.00916 0.00032 0 0 0"/>
            <joint name="j3" type="slide" range="-0.2 0" actuatorfrcrange="-150 150" armature="0.5"/>
            <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 -0.1"/>
            <body name="tool" pos="0 0 -0.25">
              <inertial mass="0.4" pos="0 0.01 -0.02" fullinertia="0.000206536 0.000203333 0.000236798 0 1.03518e-05 0"/>
              <joint name="j4" range="-3.1 3.1" actuatorfrcrange="-6 6" armature="0.01"/>
              <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0.01 -0.02"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general class="arm" name="j1" joint="j1" ctrlrange="-2.5 2.5"/>
    <general class="arm" name="j2" joint="j2" ctrlrange="-2.6 2.6"/>
    <general class="arm" name="j3" joint="j3" ctrlrange="-0.2 0" gainprm="5000" biasprm="0 -5000 -500"/>
    <general class="arm" name="j4" joint="j4" ctrlrange="-3.1 3.1" gainprm="50" biasprm="0 -50 -5"/>
  </actuator>
</mujoco>
