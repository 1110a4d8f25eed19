<!-- Written for the tests: one MJCF with each feature of the "bring your own character" subset
     (README, "Bring your own character"): euler with compiler eulerseq, xyaxes, axisangle and zaxis on
     bodies and geoms, <include>, <frame>, <contact><exclude>, cylinder and ellipsoid geoms, a hinge
     without range, joint damping and springs (stiffness to springref), bodies of 1, 2 and 3 hinges,
     hinges off the body origin and two hinges of one body at different pivots (the ankle), a joint-less
     body between two jointed ones, and motor, general and velocity actuators. -->
<mujoco model="byoc_features">
  <compiler angle="degree" eulerseq="zyx" inertiafromgeom="true"/>
  <option timestep="0.005"/>
  <default>
    <joint armature="0.01" damping="0.5"/>
    <geom density="1000"/>
    <default class="springy">
      <joint stiffness="40" springref="10" damping="2"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="pelvis" pos="0 0 1" euler="10 5 -3">
      <freejoint name="root"/>
      <geom name="pelvis" type="ellipsoid" size="0.12 0.09 0.07"/>
      <frame pos="0 0 0.1" euler="0 0 20">
        <body name="chest" pos="0 0 0.05" xyaxes="1 0.1 0 -0.1 1 0.05">
          <joint name="waist_x" axis="1 0 0" range="-40 40" class="springy"/>
          <joint name="waist_y" axis="0 1 0" range="-30 60" class="springy"/>
          <geom name="chest" type="cylinder" size="0.08 0.12" pos="0 0 0.12"/>
          <body name="neck" pos="0 0 0.26">
            <geom name="neck" type="capsule" size="0.03 0.03" zaxis="0.1 0 1"/>
            <body name="head" pos="0 0 0.08">
              <joint name="head_z" axis="0 0 1"/>
              <geom name="head" type="sphere" size="0.09" pos="0 0 0.08"/>
            </body>
          </body>
          <include file="byoc_arm.xml"/>
        </body>
      </frame>
      <body name="thigh" pos="0 -0.1 -0.05" axisangle="1 0 0 5">
        <joint name="hip_x" axis="1 0 0" range="-30 30"/>
        <joint name="hip_y" axis="0 1 0" range="-90 30" stiffness="25"/>
        <joint name="hip_z" axis="0 0 1" range="-40 40"/>
        <geom name="thigh" type="capsule" fromto="0 0 0 0 0 -0.4" size="0.05"/>
        <body name="shin" pos="0 0 -0.42">
          <joint name="knee" pos="0 0 0.02" axis="0 1 0" range="0 150" damping="1.5"/>
          <geom name="shin" type="cylinder" fromto="0 0 0 0 0 -0.38" size="0.04"/>
          <body name="foot" pos="0 0 -0.42">
            <joint name="ankle_y" pos="0 0 0.04" axis="0 1 0" range="-40 40"/>
            <joint name="ankle_x" pos="0.01 0 0.02" axis="1 0 0.5" range="-30 30"/>
            <geom name="foot" type="box" size="0.1 0.04 0.02" pos="0.04 0 0" euler="0 3 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="pelvis" body2="thigh"/>
  </contact>
  <actuator>
    <motor joint="waist_x" gear="100" ctrlrange="-1 1"/>
    <general joint="waist_y" gainprm="200" biastype="affine" biasprm="0 -200 -20" forcerange="-80 80"/>
    <general joint="hip_x" gainprm="150" ctrlrange="-1 1"/>
    <velocity joint="knee" kv="10" forcerange="-120 120"/>
    <position joint="hip_y" kp="300" kv="30" forcerange="-150 150"/>
  </actuator>
</mujoco>
