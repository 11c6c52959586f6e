<mujoco model="pioneer3at">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" solver="Newton" iterations="20" ls_iterations="10"/>

  <asset>
    <material name="p3at_body" rgba="0.45 0.26 0.24 1"/>
    <material name="p3at_black" rgba="0.08 0.08 0.08 1"/>
    <material name="p3at_tyre" rgba="0.05 0.05 0.05 1"/>
    <material name="p3at_hub" rgba="0.6 0.6 0.6 1"/>
    <material name="p3at_laser" rgba="0.3 0.33 0.4 1"/>
    <material name="p3at_camera" rgba="0.15 0.15 0.15 1"/>
    <mesh name="p3at_body" file="assets/p3at_body.obj"/>
  </asset>

  <default>
    <default class="p3at">
      <site group="4" rgba="0.9 0.9 0.1 1"/>
      <default class="p3at_visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="p3at_collision">
        <geom group="3"/>
        <default class="p3at_wheel">
          <!-- priority 1: this friction and solimp, not the floor's, are used at wheel-floor contacts. -->
          <!-- solimp: a soft 3 mm tyre layer, so that friction follows the slip (README, Skid steer). -->
          <geom type="ellipsoid" priority="1" condim="3" friction="1 0.005 0.0001" solimp="0.05 0.9 0.003 0.5 2"/>
        </default>
        <default class="p3at_bumper">
          <!-- priority 2: this friction is used at every bumper contact (pushing the box). -->
          <geom priority="2" condim="3" friction="0.2 0.005 0.0001"/>
        </default>
      </default>
      <default class="p3at_sonar">
        <site type="box" size="0.006 0.02 0.02"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="p3at">
      <freejoint name="root"/>
      <!-- inertia: the body mesh as a uniform solid (trimesh mass properties, models/meshes.py). -->
      <inertial pos="0 0 0.173351" mass="8.8" diaginertia="0.0809273 0.163268 0.197328"/>
      <geom name="chassis" class="p3at_collision" type="box" size="0.224 0.14 0.091" pos="0 0 0.171"/>
      <geom name="top_plate" class="p3at_collision" type="box" size="0.224 0.15 0.0075" pos="0 0 0.2695"/>
      <geom name="bumper" class="p3at_bumper" type="box" size="0.015 0.14 0.035" pos="0.239 0 0.13"/>
      <geom name="rear_bumper" class="p3at_bumper" type="box" size="0.015 0.14 0.035" pos="-0.239 0 0.13"/>
      <geom class="p3at_visual" type="mesh" mesh="p3at_body" material="p3at_body"/>
      <geom class="p3at_visual" type="box" size="0.224 0.15 0.0075" pos="0 0 0.2695" material="p3at_black"/>
      <geom class="p3at_visual" type="box" size="0.015 0.14 0.035" pos="0.239 0 0.13" material="p3at_black"/>
      <geom class="p3at_visual" type="box" size="0.015 0.14 0.035" pos="-0.239 0 0.13" material="p3at_black"/>
      <geom class="p3at_visual" type="box" size="0.078 0.0775 0.0515" pos="0.12 0.007 0.3185" material="p3at_laser"/>
      <geom class="p3at_visual" type="box" size="0.03 0.045 0.03" pos="0.13 0 0.36" material="p3at_camera"/>
      <site name="imu" pos="0 0 0.2" size="0.01"/>
      <site name="laser" pos="0.16 0.007 0.34" size="0.01"/>
      <!-- fovy: the VC-C4's 47.5 deg horizontal field of view at its widest zoom, at 4:3. -->
      <camera name="onboard" pos="0.161 0 0.36" xyaxes="0 -1 0 0.0871557 0 0.996195" fovy="36.5266"/>
      <site name="sonar_0" class="p3at_sonar" pos="0.147 0.136 0.23" euler="0 0 1.57079633"/>
      <site name="sonar_1" class="p3at_sonar" pos="0.193 0.119 0.23" euler="0 0 0.872664626"/>
      <site name="sonar_2" class="p3at_sonar" pos="0.227 0.079 0.23" euler="0 0 0.523598776"/>
      <site name="sonar_3" class="p3at_sonar" pos="0.245 0.027 0.23" euler="0 0 0.174532925"/>
      <site name="sonar_4" class="p3at_sonar" pos="0.245 -0.027 0.23" euler="0 0 -0.174532925"/>
      <site name="sonar_5" class="p3at_sonar" pos="0.227 -0.079 0.23" euler="0 0 -0.523598776"/>
      <site name="sonar_6" class="p3at_sonar" pos="0.193 -0.119 0.23" euler="0 0 -0.872664626"/>
      <site name="sonar_7" class="p3at_sonar" pos="0.147 -0.136 0.23" euler="0 0 -1.57079633"/>
      <site name="sonar_8" class="p3at_sonar" pos="-0.144 -0.136 0.23" euler="0 0 -1.57079633"/>
      <site name="sonar_9" class="p3at_sonar" pos="-0.189 -0.119 0.23" euler="0 0 -2.26892803"/>
      <site name="sonar_10" class="p3at_sonar" pos="-0.223 -0.079 0.23" euler="0 0 -2.61799388"/>
      <site name="sonar_11" class="p3at_sonar" pos="-0.241 -0.027 0.23" euler="0 0 -2.96705973"/>
      <site name="sonar_12" class="p3at_sonar" pos="-0.241 0.027 0.23" euler="0 0 2.96705973"/>
      <site name="sonar_13" class="p3at_sonar" pos="-0.223 0.079 0.23" euler="0 0 2.61799388"/>
      <site name="sonar_14" class="p3at_sonar" pos="-0.189 0.119 0.23" euler="0 0 2.26892803"/>
      <site name="sonar_15" class="p3at_sonar" pos="-0.144 0.136 0.23" euler="0 0 1.57079633"/>
      <body name="front_left_wheel" pos="0.133 0.197 0.111">
        <joint name="front_left_wheel" axis="0 1 0" damping="0.01"/>
        <inertial pos="0 0 0" mass="0.8" diaginertia="0.00317147 0.0049284 0.00317147"/>
        <geom name="front_left_wheel_geom" class="p3at_wheel" size="0.111 0.0515 0.111"/>
        <geom class="p3at_visual" type="cylinder" size="0.111 0.0515" zaxis="0 1 0" material="p3at_tyre"/>
        <geom class="p3at_visual" type="cylinder" size="0.06105 0.0535" zaxis="0 1 0" material="p3at_hub"/>
      </body>
      <body name="rear_left_wheel" pos="-0.133 0.197 0.111">
        <joint name="rear_left_wheel" axis="0 1 0" damping="0.01"/>
        <inertial pos="0 0 0" mass="0.8" diaginertia="0.00317147 0.0049284 0.00317147"/>
        <geom name="rear_left_wheel_geom" class="p3at_wheel" size="0.111 0.0515 0.111"/>
        <geom class="p3at_visual" type="cylinder" size="0.111 0.0515" zaxis="0 1 0" material="p3at_tyre"/>
        <geom class="p3at_visual" type="cylinder" size="0.06105 0.0535" zaxis="0 1 0" material="p3at_hub"/>
      </body>
      <body name="front_right_wheel" pos="0.133 -0.197 0.111">
        <joint name="front_right_wheel" axis="0 1 0" damping="0.01"/>
        <inertial pos="0 0 0" mass="0.8" diaginertia="0.00317147 0.0049284 0.00317147"/>
        <geom name="front_right_wheel_geom" class="p3at_wheel" size="0.111 0.0515 0.111"/>
        <geom class="p3at_visual" type="cylinder" size="0.111 0.0515" zaxis="0 1 0" material="p3at_tyre"/>
        <geom class="p3at_visual" type="cylinder" size="0.06105 0.0535" zaxis="0 1 0" material="p3at_hub"/>
      </body>
      <body name="rear_right_wheel" pos="-0.133 -0.197 0.111">
        <joint name="rear_right_wheel" axis="0 1 0" damping="0.01"/>
        <inertial pos="0 0 0" mass="0.8" diaginertia="0.00317147 0.0049284 0.00317147"/>
        <geom name="rear_right_wheel_geom" class="p3at_wheel" size="0.111 0.0515 0.111"/>
        <geom class="p3at_visual" type="cylinder" size="0.111 0.0515" zaxis="0 1 0" material="p3at_tyre"/>
        <geom class="p3at_visual" type="cylinder" size="0.06105 0.0535" zaxis="0 1 0" material="p3at_hub"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- ctrlrange: top speed / wheel radius. forcerange: out-torques the lateral scrub of a skid turn (README, models/specs.py). -->
    <velocity name="front_left_wheel" joint="front_left_wheel" kv="30" ctrlrange="-6.30631 6.30631" forcerange="-2.64655 2.64655"/>
    <velocity name="rear_left_wheel" joint="rear_left_wheel" kv="30" ctrlrange="-6.30631 6.30631" forcerange="-2.64655 2.64655"/>
    <velocity name="front_right_wheel" joint="front_right_wheel" kv="30" ctrlrange="-6.30631 6.30631" forcerange="-2.64655 2.64655"/>
    <velocity name="rear_right_wheel" joint="rear_right_wheel" kv="30" ctrlrange="-6.30631 6.30631" forcerange="-2.64655 2.64655"/>
  </actuator>

  <sensor>
    <jointpos name="front_left_wheel_pos" joint="front_left_wheel"/>
    <jointpos name="rear_left_wheel_pos" joint="rear_left_wheel"/>
    <jointpos name="front_right_wheel_pos" joint="front_right_wheel"/>
    <jointpos name="rear_right_wheel_pos" joint="rear_right_wheel"/>
    <jointvel name="front_left_wheel_vel" joint="front_left_wheel"/>
    <jointvel name="rear_left_wheel_vel" joint="rear_left_wheel"/>
    <jointvel name="front_right_wheel_vel" joint="front_right_wheel"/>
    <jointvel name="rear_right_wheel_vel" joint="rear_right_wheel"/>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>
    <framexaxis name="compass" objtype="site" objname="imu"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0 1 0 0 0 0 0 0 0" ctrl="0 0 0 0"/>
  </keyframe>
</mujoco>
