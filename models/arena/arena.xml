<mujoco model="arena">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" solver="Newton" iterations="20" ls_iterations="10"/>
  <visual>
    <headlight diffuse="0.4 0.4 0.4" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="960"/>
  </visual>


  <asset>
    <texture name="arena_sky" type="skybox" builtin="gradient" rgb1="0.6 0.7 0.8" rgb2="0.2 0.25 0.3" width="512" height="512"/>
    <texture name="arena_grid" type="2d" builtin="checker" mark="edge" rgb1="0.55 0.55 0.55" rgb2="0.5 0.5 0.5" markrgb="0.4 0.4 0.4" width="300" height="300"/>
    <material name="arena_floor" texture="arena_grid" texuniform="true" texrepeat="8 8" rgba="0.55 0.55 0.55 1" reflectance="0"/>
    <material name="arena_wall" rgba="0.8 0.8 0.78 1"/>
    <material name="arena_goal" rgba="0.9 0.9 0.9 0.35"/>
  </asset>

  <default>
    <default class="arena">
      <default class="arena_visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="arena_collision">
        <geom group="3" friction="0.6 0.005 0.0001"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 8" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1" castshadow="false"/>
    <light name="key" pos="3 -3 6" dir="-0.4 0.4 -1" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
    <geom name="floor" class="arena_collision" type="plane" size="4 4 0.05"/>
    <geom name="floor_visual" class="arena_visual" type="plane" size="4 4 0.05" material="arena_floor"/>
    <geom name="wall_px" class="arena_collision" type="box" pos="4.05 0 0.25" size="0.05 4.1 0.25"/>
    <geom name="wall_px_visual" class="arena_visual" type="box" pos="4.05 0 0.25" size="0.05 4.1 0.25" material="arena_wall"/>
    <geom name="wall_nx" class="arena_collision" type="box" pos="-4.05 0 0.25" size="0.05 4.1 0.25"/>
    <geom name="wall_nx_visual" class="arena_visual" type="box" pos="-4.05 0 0.25" size="0.05 4.1 0.25" material="arena_wall"/>
    <geom name="wall_py" class="arena_collision" type="box" pos="0 4.05 0.25" size="4.1 0.05 0.25"/>
    <geom name="wall_py_visual" class="arena_visual" type="box" pos="0 4.05 0.25" size="4.1 0.05 0.25" material="arena_wall"/>
    <geom name="wall_ny" class="arena_collision" type="box" pos="0 -4.05 0.25" size="4.1 0.05 0.25"/>
    <geom name="wall_ny_visual" class="arena_visual" type="box" pos="0 -4.05 0.25" size="4.1 0.05 0.25" material="arena_wall"/>
    <camera name="overhead" pos="0 0 11" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <camera name="tracking" mode="trackcom" pos="0 -4.5 4.5" xyaxes="1 0 0 0 0.7071 0.7071" fovy="50"/>
    <body name="goal" mocap="true" pos="2.5 2.5 0" childclass="arena">
      <geom name="goal_marker" class="arena_visual" type="cylinder" size="0.3 0.002" pos="0 0 0.002" material="arena_goal"/>
      <site name="goal" size="0.03" rgba="0.9 0.9 0.9 1"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="home" mpos="2.5 2.5 0" mquat="1 0 0 0"/>
  </keyframe>
</mujoco>
