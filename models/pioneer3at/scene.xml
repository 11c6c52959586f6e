<mujoco model="pioneer3at scene">
  <include file="pioneer3at.xml"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" solver="Newton" iterations="20" ls_iterations="10"/>

  <statistic center="0 0 0.2" extent="1.5"/>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="150" elevation="-25" offwidth="800" offheight="600"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.6 0.7 0.8" rgb2="0.2 0.25 0.3" width="512" height="512"/>
    <texture name="groundplane" type="2d" builtin="checker" mark="edge" rgb1="0.55 0.55 0.55" rgb2="0.5 0.5 0.5" markrgb="0.4 0.4 0.4" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1" castshadow="false"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" friction="0.6 0.005 0.0001"/>
    <camera name="render" pos="1.1 -1.0 0.7" xyaxes="0.67 0.74 0 -0.3 0.27 0.91" fovy="45"/>
  </worldbody>
</mujoco>
