<mujoco model="pioneer3dx">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" solver="Newton" iterations="20" ls_iterations="10"/>

  <asset>
    <material name="p3dx_body" rgba="0.45 0.26 0.24 1"/>
    <material name="p3dx_black" rgba="0.08 0.08 0.08 1"/>
    <material name="p3dx_tyre" rgba="0.05 0.05 0.05 1"/>
    <material name="p3dx_hub" rgba="0.6 0.6 0.6 1"/>
    <material name="p3dx_laser" rgba="0.3 0.33 0.4 1"/>
    <material name="p3dx_camera" rgba="0.15 0.15 0.15 1"/>
    <mesh name="p3dx_body" file="assets/p3dx_body.obj"/>
    <mesh name="p3dx_deck" file="assets/p3dx_deck.obj"/>
    <mesh name="p3dx_front_bumper" file="assets/p3dx_front_bumper.obj"/>
    <mesh name="p3dx_rear_bumper" file="assets/p3dx_rear_bumper.obj"/>
  </asset>

  <default>
    <default class="p3dx">
      <site group="4" rgba="0.9 0.9 0.1 1"/>
      <default class="p3dx_visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="p3dx_collision">
        <geom group="3"/>
        <default class="p3dx_wheel">
          <!-- priority 1: this friction and solimp, not the floor's, are used at wheel-floor contacts. -->
          <!-- solimp: a soft 3 mm tyre layer, so that friction follows the slip (README, Skid steer). -->
          <geom type="ellipsoid" priority="1" condim="3" friction="1 0.005 0.0001" solimp="0.05 0.9 0.003 0.5 2"/>
        </default>
        <default class="p3dx_bumper">
          <!-- priority 2: this friction is used at every bumper contact (pushing the box). -->
          <geom priority="2" condim="3" friction="0.2 0.005 0.0001"/>
        </default>
        <default class="p3dx_caster">
          <geom type="sphere" priority="1" condim="3" friction="1 0.005 0.0001"/>
        </default>
      </default>
      <default class="p3dx_sonar">
        <site type="box" size="0.006 0.02 0.02"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="p3dx">
      <freejoint name="root"/>
      <!-- inertia: the body mesh as a uniform solid (trimesh mass properties, models/meshes.py). -->
      <inertial pos="-0.045 0 0.146" mass="7.8" diaginertia="0.0448973 0.119184 0.147774"/>
      <geom name="chassis" class="p3dx_collision" type="box" size="0.2175 0.1245 0.056" pos="-0.045 0 0.146"/>
      <geom name="top_plate" class="p3dx_collision" type="box" size="0.2175 0.1905 0.0075" pos="-0.045 0 0.2095"/>
      <geom name="bumper" class="p3dx_bumper" type="box" size="0.0125 0.17 0.03" pos="0.185 0 0.09"/>
      <geom name="rear_bumper" class="p3dx_bumper" type="box" size="0.0125 0.17 0.03" pos="-0.275 0 0.09"/>
      <geom class="p3dx_visual" type="mesh" mesh="p3dx_body" material="p3dx_body"/>
      <geom class="p3dx_visual" type="mesh" mesh="p3dx_deck" material="p3dx_black"/>
      <geom class="p3dx_visual" type="mesh" mesh="p3dx_front_bumper" material="p3dx_black"/>
      <geom class="p3dx_visual" type="mesh" mesh="p3dx_rear_bumper" material="p3dx_black"/>
      <geom class="p3dx_visual" type="box" size="0.078 0.0775 0.0515" pos="0.018 0 0.2585" material="p3dx_laser"/>
      <geom class="p3dx_visual" type="box" size="0.03 0.045 0.03" pos="0.1 0 0.3" material="p3dx_camera"/>
      <site name="imu" pos="0 0 0.15" size="0.01"/>
      <site name="laser" pos="0.018 0 0.28" size="0.01"/>
      <!-- fovy: the VC-C4's 47.5 deg horizontal field of view at its widest zoom, at 4:3. -->
      <camera name="onboard" pos="0.131 0 0.3" xyaxes="0 -1 0 0.052336 0 0.99863" fovy="36.5266"/>
      <site name="sonar_0" class="p3dx_sonar" pos="0.069 0.136 0.175" euler="0 0 1.57079633"/>
      <site name="sonar_1" class="p3dx_sonar" pos="0.114 0.119 0.175" euler="0 0 0.872664626"/>
      <site name="sonar_2" class="p3dx_sonar" pos="0.148 0.078 0.175" euler="0 0 0.523598776"/>
      <site name="sonar_3" class="p3dx_sonar" pos="0.166 0.027 0.175" euler="0 0 0.174532925"/>
      <site name="sonar_4" class="p3dx_sonar" pos="0.166 -0.027 0.175" euler="0 0 -0.174532925"/>
      <site name="sonar_5" class="p3dx_sonar" pos="0.148 -0.078 0.175" euler="0 0 -0.523598776"/>
      <site name="sonar_6" class="p3dx_sonar" pos="0.114 -0.119 0.175" euler="0 0 -0.872664626"/>
      <site name="sonar_7" class="p3dx_sonar" pos="0.069 -0.136 0.175" euler="0 0 -1.57079633"/>
      <body name="left_wheel" pos="0 0.158 0.0975">
        <joint name="left_wheel" axis="0 1 0" damping="0.01"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.00128032 0.00237656 0.00128032"/>
        <geom name="left_wheel_geom" class="p3dx_wheel" size="0.0975 0.0235 0.0975"/>
        <geom class="p3dx_visual" type="cylinder" size="0.0975 0.0235" zaxis="0 1 0" material="p3dx_tyre"/>
        <geom class="p3dx_visual" type="cylinder" size="0.053625 0.0255" zaxis="0 1 0" material="p3dx_hub"/>
      </body>
      <body name="right_wheel" pos="0 -0.158 0.0975">
        <joint name="right_wheel" axis="0 1 0" damping="0.01"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.00128032 0.00237656 0.00128032"/>
        <geom name="right_wheel_geom" class="p3dx_wheel" size="0.0975 0.0235 0.0975"/>
        <geom class="p3dx_visual" type="cylinder" size="0.0975 0.0235" zaxis="0 1 0" material="p3dx_tyre"/>
        <geom class="p3dx_visual" type="cylinder" size="0.053625 0.0255" zaxis="0 1 0" material="p3dx_hub"/>
      </body>
      <body name="caster_swivel" pos="-0.185 0 0.0875">
        <joint name="caster_swivel" axis="0 0 1" damping="0.002"/>
        <inertial pos="-0.013 0 0" mass="0.1" diaginertia="3.41667e-05 4.16667e-05 3.41667e-05"/>
        <geom class="p3dx_visual" type="box" size="0.025 0.02 0.025" pos="-0.013 0 0" material="p3dx_hub"/>
        <body name="caster_wheel" pos="-0.026 0 -0.05">
          <joint name="caster_wheel" axis="0 1 0" damping="0.002"/>
          <inertial pos="0 0 0" mass="0.1" diaginertia="4.33726e-05 7.03125e-05 4.33726e-05"/>
          <geom name="caster_wheel_geom" class="p3dx_caster" size="0.0375"/>
          <geom class="p3dx_visual" type="cylinder" size="0.0375 0.0157" zaxis="0 1 0" material="p3dx_tyre"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- ctrlrange: top speed / wheel radius. forcerange: climbs the rated 25% grade with a 1.5 margin (README, models/specs.py). -->
    <velocity name="left_wheel" joint="left_wheel" kv="5" ctrlrange="-12.3077 12.3077" forcerange="-1.56586 1.56586"/>
    <velocity name="right_wheel" joint="right_wheel" kv="5" ctrlrange="-12.3077 12.3077" forcerange="-1.56586 1.56586"/>
  </actuator>

  <sensor>
    <jointpos name="left_wheel_pos" joint="left_wheel"/>
    <jointpos name="right_wheel_pos" joint="right_wheel"/>
    <jointvel name="left_wheel_vel" joint="left_wheel"/>
    <jointvel name="right_wheel_vel" joint="right_wheel"/>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>
    <framexaxis name="compass" objtype="site" objname="imu"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0 1 0 0 0 0 0 0 0" ctrl="0 0"/>
  </keyframe>
</mujoco>
