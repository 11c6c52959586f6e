<mujoco model="crate">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" solver="Newton" iterations="20" ls_iterations="10"/>

  <asset>
    <material name="crate_material" rgba="0.4 0.3 0.22 1"/>
  </asset>

  <default>
    <default class="crate">
      <default class="crate_visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="crate_collision">
        <geom group="3" friction="0.5 0.005 0.0001"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="crate" childclass="crate">
      <geom name="crate_geom" class="crate_collision" type="box" size="0.25 0.2 0.2" pos="0 0 0.2"/>
      <geom name="crate_visual" class="crate_visual" type="box" size="0.25 0.2 0.2" pos="0 0 0.2" material="crate_material"/>
    </body>
  </worldbody>
</mujoco>
