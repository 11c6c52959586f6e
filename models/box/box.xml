<mujoco model="box">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" solver="Newton" iterations="20" ls_iterations="10"/>

  <asset>
    <material name="box_cardboard" rgba="0.72 0.62 0.5 1"/>
    <material name="box_blob_blue" rgba="0.05 0.2 0.95 1"/>
    <material name="box_blob_green" rgba="0.05 0.8 0.1 1"/>
    <material name="box_blob_red" rgba="0.95 0.05 0.05 1"/>
    <material name="box_blob_yellow" rgba="0.95 0.85 0.05 1"/>
  </asset>

  <default>
    <default class="box">
      <default class="box_visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="box_collision">
        <!-- priority 1: this friction, not the floor's, is used at box-floor contacts. -->
        <geom group="3" priority="1" condim="3" friction="0.4 0.005 0.0001"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="box" pos="0 0 0.25" childclass="box">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="12" diaginertia="0.89 1.69 2.08"/>
      <geom name="box_geom" class="box_collision" type="box" size="0.6 0.4 0.25"/>
      <geom name="box_visual" class="box_visual" type="box" size="0.6 0.4 0.25" material="box_cardboard"/>
      <geom name="blob_px_0" class="box_visual" type="cylinder" size="0.16 0.001" pos="0.602 0 0.05" zaxis="1 0 0" material="box_blob_blue"/>
      <geom name="blob_nx_0" class="box_visual" type="cylinder" size="0.11 0.001" pos="-0.602 0.2 0.05" zaxis="-1 0 0" material="box_blob_green"/>
      <geom name="blob_nx_1" class="box_visual" type="cylinder" size="0.11 0.001" pos="-0.602 -0.2 0.05" zaxis="-1 0 0" material="box_blob_green"/>
      <geom name="blob_py_0" class="box_visual" type="cylinder" size="0.16 0.001" pos="-0.2 0.402 0.05" zaxis="0 1 0" material="box_blob_blue"/>
      <geom name="blob_py_1" class="box_visual" type="cylinder" size="0.08 0.001" pos="0.25 0.402 0.05" zaxis="0 1 0" material="box_blob_blue"/>
      <geom name="blob_ny_0" class="box_visual" type="cylinder" size="0.13 0.001" pos="0.25 -0.402 0.05" zaxis="0 -1 0" material="box_blob_red"/>
      <geom name="blob_ny_1" class="box_visual" type="cylinder" size="0.13 0.001" pos="-0.25 -0.402 0.05" zaxis="0 -1 0" material="box_blob_yellow"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="home" qpos="0 0 0.25 1 0 0 0"/>
  </keyframe>
</mujoco>
