<mujoco model="teleoperation">
  <!-- The Kraft-style master at an operator station and the CESARm-style slave at a
       remote site 3 m away, both facing +x. Arm geoms make no MuJoCo contacts: every
       contact force in this product is the paper's explicit spring/damper (eq 28). -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast"/>

  <statistic center="0.4 0 0.8" extent="2.2"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="150" elevation="-20"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
      reflectance="0.2"/>
    <model name="kraft" file="kraft.xml"/>
    <model name="cesarm" file="cesarm.xml"/>
  </asset>

  <worldbody>
    <light pos="0 0 3.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" contype="0"
      conaffinity="0"/>

    <!-- Operator station: a desk, 0.72 m high, with the master on it. -->
    <geom name="desk" type="box" pos="0 -1.5 0.36" size="0.35 0.45 0.36" rgba="0.45 0.35 0.25 1"
      contype="0" conaffinity="0"/>
    <frame name="operator_station" pos="0 -1.5 0.72">
      <attach model="kraft" body="base" prefix="master_"/>
    </frame>

    <!-- Remote site: a 0.5 m pedestal with the slave on it. -->
    <geom name="pedestal" type="cylinder" pos="0 1.5 0.25" size="0.2 0.25" rgba="0.3 0.3 0.32 1"
      contype="0" conaffinity="0"/>
    <frame name="remote_site" pos="0 1.5 0.5">
      <attach model="cesarm" body="base" prefix="slave_"/>
    </frame>
  </worldbody>

  <keyframe>
    <key name="home" qpos="0 0.7854 -0.7854 0 0 0  0 0.7854 0 1.5708 0 0.7854 0"
      ctrl="0 0 0 0 0  0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
