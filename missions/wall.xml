<!-- Mission 2 (thesis §4.3): stand before a 7 m vertical wall, take off straight up,
     pitch forward over the top and land on it. The wall is one box: its face is the side at
     x = wall_x_m, its flat top (wall_depth_m deep) is where the robot lands.
     The numbers here are those of wall.toml (the file the code reads; a test checks they agree,
     and the mission applies wall.toml's values to these geoms by name).
     Open it as it is in MuJoCo's viewer: python -m mujoco.viewer, option mjcf set to
     missions/wall.xml (two dashes before mjcf on the command line; an XML comment
     may not hold them). -->
<mujoco model="rhex wall">
  <include file="../assets/rhex.xml"/>
  <!-- MuJoCo resolves an included file's meshdir against the top file's folder: re-point it. -->
  <compiler meshdir="../assets/meshes"/>

  <statistic center="2 0 3.5" extent="5"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="-90" elevation="-15"/>
    <map zfar="200"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0" width="64" height="384"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.25 0.3 0.35"
             rgb2="0.15 0.2 0.25" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
    <texture type="2d" name="bricks" builtin="checker" rgb1="0.55 0.3 0.22" rgb2="0.5 0.27 0.2"
             width="64" height="64"/>
    <material name="wall" texture="bricks" texuniform="true" texrepeat="4 4"/>
  </asset>

  <worldbody>
    <light pos="3 -4 12" dir="0 0.3 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane"/>
    <!-- The wall: face at wall_x_m = 1, height wall_height_m = 7, top wall_depth_m = 4 deep.
         Box centre and half sizes. -->
    <geom name="wall" type="box" pos="3 0 3.5" size="2 1.5 3.5" material="wall"/>
  </worldbody>
</mujoco>
