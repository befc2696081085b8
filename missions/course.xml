<!-- The course missions' world before a course is laid (issue 12): the robot with its
     rangefinders on flat ground. rhex_mj.missions.course.terrain adds the seeded course's boxes
     to it with MjSpec (from missions/course.toml's course.seed, course.difficulty and
     course.length_m) and moves the floor plane under the course's deepest gap; a course written
     out with python -m rhex_mj.mission course (its world XML) opens on its own.
     Open this one as it is in MuJoCo's viewer: python -m mujoco.viewer, option mjcf set to
     missions/course.xml (two dashes before mjcf on the command line). -->
<mujoco model="rhex course">
  <include file="course_robot.xml"/>

  <statistic center="5 0 0.5" extent="6"/>

  <asset>
    <texture type="2d" name="grass" builtin="checker" mark="edge" rgb1="0.3 0.42 0.22"
             rgb2="0.25 0.36 0.18" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grass" texture="grass" texuniform="true" texrepeat="2 2"/>
  </asset>

  <worldbody>
    <!-- The floor: the flat ground at z = 0 here; under a course, its deepest gap's bottom. -->
    <geom name="floor" type="plane" size="0 0 0.05" material="grass"/>
  </worldbody>
</mujoco>
