<mujoco model="arena scene">
  <include file="arena.xml"/>

  <statistic center="0 0 0" extent="6"/>

  <visual>
    <global azimuth="135" elevation="-45"/>
  </visual>
</mujoco>
