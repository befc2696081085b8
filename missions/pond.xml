<!-- Mission 1 (thesis §4.2): walk toward a 5 m pond, fly over it, land on the far bank.
     The robot walks on the near bank's top (z = 0); the pond is a pit between the banks with
     water drawn in it, not colliding: anything of the robot below the water surface is a
     failure the mission judge sees, not a splash the physics makes.
     The numbers here are those of pond.toml (the file the code reads; a test checks they agree,
     and the mission applies pond.toml's values to these geoms by name).
     Open it as it is in MuJoCo's viewer: python -m mujoco.viewer, option mjcf set to
     missions/pond.xml (two dashes before mjcf on the command line; an XML comment
     may not hold them). -->
<mujoco model="rhex pond">
  <include file="../assets/rhex.xml"/>
  <!-- MuJoCo resolves an included file's meshdir against the top file's folder: re-point it. -->
  <compiler meshdir="../assets/meshes"/>

  <statistic center="10 0 0.5" extent="6"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="-90" elevation="-15"/>
    <map zfar="200"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0" width="64" height="384"/>
    <texture type="2d" name="grass" builtin="checker" mark="edge" rgb1="0.3 0.42 0.22"
             rgb2="0.25 0.36 0.18" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="bank" texture="grass" texuniform="true" texrepeat="2 2"/>
    <material name="mud" rgba="0.35 0.27 0.18 1"/>
    <material name="water" rgba="0.15 0.35 0.7 0.55" specular="0.6" shininess="0.8"/>
  </asset>

  <worldbody>
    <light pos="10 -3 12" dir="0 0.25 -1" directional="true"/>
    <!-- The pond's floor under everything (z = pond_floor_z_m). -->
    <geom name="pond_floor" type="plane" pos="0 0 -1" size="0 0 0.05" material="mud"/>
    <!-- Near bank: x from -5 to pond_x0_m = 8.5, top at z = 0. Box centre and half sizes. -->
    <geom name="near_bank" type="box" pos="1.75 0 -0.5" size="6.75 1.5 0.5" material="bank"/>
    <!-- Far bank: x from pond_x1_m = 13.5 to 38.5, top at z = 0. -->
    <geom name="far_bank" type="box" pos="26 0 -0.5" size="12.5 1.5 0.5" material="bank"/>
    <!-- Water: between the banks, surface at water_surface_z_m = -0.3; drawn only. -->
    <geom name="water" type="box" pos="11 0 -0.65" size="2.5 1.5 0.35" material="water"
          contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
