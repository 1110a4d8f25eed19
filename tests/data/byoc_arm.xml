<!-- Included by byoc_features.xml (<include file="byoc_arm.xml"/> inside the chest body). -->
<mujoco>
  <body name="upper_arm" pos="0 -0.15 0.2" euler="0 0 90">
    <joint name="shoulder_x" axis="1 0 0" range="-90 90"/>
    <joint name="shoulder_z" axis="0 0 1" range="-60 60"/>
    <geom name="upper_arm" type="capsule" fromto="0 0 0 0 0 -0.25" size="0.035"/>
    <body name="forearm" pos="0 0 -0.27">
      <joint name="elbow" axis="0 1 0" range="-150 0"/>
      <geom name="forearm" type="ellipsoid" size="0.03 0.03 0.12" pos="0 0 -0.12"/>
    </body>
  </body>
</mujoco>
