<!-- The robot of the course missions (issue 12): rhex.xml with its rangefinders, and the look
     every course shares. Included by missions/course.xml and by every course world the generator
     writes (rhex_mj.missions.course.terrain), so the sensors are declared once.
     Each rangefinder casts along its mount's +z (the sites range_* of rhex.xml) and reads the
     distance to the first world surface, or -1 when nothing is hit within reach; it never sees
     the torso (the mounts' own body) and the rays run between the legs. They run at their own
     rate: interval 0.02 s (50 Hz), nsample 1 (MuJoCo only skips steps with nsample >= 1; with
     interval alone it still casts every step). A periodic sensor's value in sensordata is that
     of its last computation, which can be one step short of a period old: rf_body_pos and
     rf_body_quat take the body's pose at the same instants as the rays, so a scan is put into
     the world with the pose it was taken from. -->
<mujoco model="rhex with rangefinders">
  <include file="../assets/rhex.xml"/>
  <!-- MuJoCo resolves an included file's meshdir against the top file's folder: re-point it. -->
  <compiler meshdir="../assets/meshes"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="-90" elevation="-15"/>
    <map zfar="200"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0" width="64" height="384"/>
  </asset>

  <worldbody>
    <light pos="10 -3 12" dir="0 0.25 -1" directional="true"/>
  </worldbody>

  <sensor>
    <framepos name="rf_body_pos" objtype="body" objname="torso" interval="0.02" nsample="1"/>
    <framequat name="rf_body_quat" objtype="body" objname="torso" interval="0.02" nsample="1"/>
    <rangefinder name="rf_range_up30" site="range_up30" interval="0.02" nsample="1"/>
    <rangefinder name="rf_range_up10" site="range_up10" interval="0.02" nsample="1"/>
    <rangefinder name="rf_range_level" site="range_level" interval="0.02" nsample="1"/>
    <rangefinder name="rf_range_down10" site="range_down10" interval="0.02" nsample="1"/>
    <rangefinder name="rf_range_down20" site="range_down20" interval="0.02" nsample="1"/>
    <rangefinder name="rf_range_down35" site="range_down35" interval="0.02" nsample="1"/>
    <rangefinder name="rf_range_down" site="range_down" interval="0.02" nsample="1"/>
  </sensor>
</mujoco>
