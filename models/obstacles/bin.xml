<mujoco model="bin">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" solver="Newton" iterations="20" ls_iterations="10"/>

  <asset>
    <material name="bin_material" rgba="0.25 0.25 0.27 1"/>
  </asset>

  <default>
    <default class="bin">
      <default class="bin_visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="bin_collision">
        <geom group="3" friction="0.5 0.005 0.0001"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="bin" childclass="bin">
      <geom name="bin_geom" class="bin_collision" type="cylinder" size="0.25 0.3" pos="0 0 0.3"/>
      <geom name="bin_visual" class="bin_visual" type="cylinder" size="0.25 0.3" pos="0 0 0.3" material="bin_material"/>
    </body>
  </worldbody>
</mujoco>
