<!--
  Hybrid RHex: a six C-legged hexapod with a thruster, after the thesis
  "Parametric Design Analysis of Hybrid RHex Robot" (numbers: Tables 3.1-3.2; see SPEC.md).

  Frames: x forward, z up, y to the left. The thesis's planar model lives in the x-z plane;
  its pitch (nose up positive) is the hinge about 0 -1 0.
  The root is four joints, in this order: slide x, slide z, pitch, yaw (yaw about the body z,
  which is the thruster axis). Roll is not modelled, as in the thesis.

  Forces that are not MuJoCo's own (thrust, rotor reaction torque, ground resistance, vertical
  drag) are applied by rhex_mj.physics.forces; this file only marks where the thruster sits,
  so a plain MuJoCo viewer shows the robot without them (it stands and walks, it never flies).
  The visual leg mesh is made by `python -m rhex_mj.meshes` (regenerates meshes/c_leg.stl).
  README.md beside this file is the model card: where each number comes from, what is modelled
  and what is not, the joints, actuators and sensors.
-->
<mujoco model="rhex">
  <compiler angle="radian" meshdir="meshes" autolimits="true"/>

  <!-- 1 ms step, implicitfast: the contact settings below were measured smooth at this step. -->
  <option timestep="0.001" integrator="implicitfast" cone="pyramidal"/>

  <default>
    <default class="rhex">
      <!-- contype 2 / conaffinity 1: robot geoms touch the world but never each other. -->
      <geom contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001"
            solref="0.007 1" solimp="0.95 0.99 0.001"/>
      <site group="5" rgba="1 0.3 0.2 1"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0"/>
        <default class="leg_visual">
          <geom type="mesh" rgba="0.12 0.12 0.12 1"/>
        </default>
      </default>
      <default class="collision">
        <geom group="3" density="0" rgba="0.9 0.5 0.1 0.5"/>
        <!-- A C-leg collides as a chain of capsules along its arc: a convex hull of the mesh
             would fill the C in. -->
        <default class="leg_segment">
          <geom type="capsule" size="0.007"/>
        </default>
      </default>
      <!-- Hip: legs turn about +y, so a growing angle moves the toe backward under the hip
           (the stance stroke of forward walking). Angle 0 points the toe straight down.
           actuatorfrcrange is the motor's torque limit on the sum of its two servo halves. -->
      <default class="hip">
        <joint type="hinge" axis="0 1 0" damping="0.0002" actuatorfrcrange="-2 2"/>
      </default>
      <!-- The hip servo is one PD, torque = kp (angle* - angle) + kv (speed* - speed),
           split in two native actuators so MuJoCo runs it every step while Python only
           changes the set-speed: hip_*_pos integrates the set-speed into the set-angle
           (kp, N m/rad); hip_*_vel is the damping on the speed error (kv, N m s/rad). -->
      <default class="hip_pos">
        <intvelocity kp="10" ctrlrange="-100 100"/>
      </default>
      <default class="hip_vel">
        <velocity kv="0.2" ctrlrange="-100 100"/>
      </default>
      <default class="toe">
        <site size="0.006"/>
      </default>
    </default>
  </default>

  <asset>
    <mesh name="c_leg" file="c_leg.stl"/>
    <material name="shell" rgba="0.75 0.78 0.82 1"/>
    <material name="duct" rgba="0.25 0.4 0.7 1"/>
  </asset>

  <!-- Each C-leg is half of the thesis's planar leg (a left and a right leg at each hip):
       mass 0.05184/2 kg, centroidal inertia 6.248e-5/2 kg m^2 about the hip axis (y). The CoM
       sits at the arc's centroid, (2r/pi, -r) with r = 0.0506 m, 0.060 m from the hip as in the
       thesis. The two in-plane axes share the polar inertia (perpendicular axes, flat arc). -->
  <worldbody>
    <!-- Body box 0.25 x 0.12 x 0.07 m, 3.15 kg (Table 3.2). Inertias: pitch (y) m(L^2+H^2)/12 =
         0.0176925, yaw (z) m(L^2+W^2)/12 = 0.020507 with W = 0.125 (Table 3.2),
         roll (x) m(W^2+H^2)/12 = 0.0050663 (not in the thesis). -->
    <body name="torso" pos="0 0 0.108" childclass="rhex">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      <joint name="root_pitch" type="hinge" axis="0 -1 0"/>
      <joint name="root_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="3.15" diaginertia="0.0050663 0.0176925 0.020507"/>
      <geom name="shell" class="visual" type="box" size="0.125 0.06 0.035" material="shell"/>
      <geom name="duct" class="visual" type="cylinder" size="0.046 0.037" material="duct"/>
      <geom name="shell_collision" class="collision" type="box" size="0.125 0.06 0.035"/>
      <!-- Thrust acts along this site's +z; a single or coaxial unit sits at the body centre
           (the middle hip, L_m = 0). rhex_mj.hardware.design adds fore/aft sites for tandem
           rotors. -->
      <site name="thruster" pos="0 0 0" size="0.01" zaxis="0 0 1"/>
      <site name="imu" pos="0 0 0" size="0.008"/>
      <!-- Rangefinder mounts (the course world's rangefinders cast along each site's +z; the
           robot itself carries no rangefinder sensor, so its other worlds pay nothing for rays).
           All on the centre line (y = 0), between the left and right legs, so no ray meets a
           leg. Forward: on the front face, tilted by its elevation above the horizontal. -->
      <site name="range_up30" pos="0.126 0 0.02" size="0.005" zaxis="0.866025 0 0.5"/>
      <site name="range_up10" pos="0.126 0 0.01" size="0.005" zaxis="0.984808 0 0.173648"/>
      <site name="range_level" pos="0.126 0 0" size="0.005" zaxis="1 0 0"/>
      <site name="range_down10" pos="0.126 0 -0.01" size="0.005" zaxis="0.984808 0 -0.173648"/>
      <site name="range_down20" pos="0.126 0 -0.02" size="0.005" zaxis="0.939693 0 -0.342020"/>
      <site name="range_down35" pos="0.126 0 -0.03" size="0.005" zaxis="0.819152 0 -0.573576"/>
      <!-- Downward, under the front of the body. -->
      <site name="range_down" pos="0.12 0 -0.036" size="0.005" zaxis="0 0 -1"/>
      <!-- Side view that follows the robot's centre of mass; x stays horizontal in the frame. -->
      <camera name="side" mode="trackcom" pos="0 -2.2 0.35" xyaxes="1 0 0 0 0.16 1"/>
      <!-- front left leg -->
      <body name="leg_fl" pos="0.125 0.08 0">
        <joint name="hip_fl" class="hip"/>
        <inertial pos="0.0322 0 -0.0506" mass="0.02592" diaginertia="1.57e-5 3.124e-5 1.57e-5"/>
        <geom class="leg_visual" mesh="c_leg"/>
        <geom class="leg_segment" fromto="0 0 0 0.0253 0 -0.0068"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0068 0.0438 0 -0.0253"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0253 0.0506 0 -0.0506"/>
        <geom class="leg_segment" fromto="0.0506 0 -0.0506 0.0438 0 -0.0759"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0759 0.0253 0 -0.0944"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0944 0 0 -0.1012"/>
        <site name="toe_fl" class="toe" pos="0 0 -0.1012"/>
      </body>
      <!-- front right leg -->
      <body name="leg_fr" pos="0.125 -0.08 0">
        <joint name="hip_fr" class="hip"/>
        <inertial pos="0.0322 0 -0.0506" mass="0.02592" diaginertia="1.57e-5 3.124e-5 1.57e-5"/>
        <geom class="leg_visual" mesh="c_leg"/>
        <geom class="leg_segment" fromto="0 0 0 0.0253 0 -0.0068"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0068 0.0438 0 -0.0253"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0253 0.0506 0 -0.0506"/>
        <geom class="leg_segment" fromto="0.0506 0 -0.0506 0.0438 0 -0.0759"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0759 0.0253 0 -0.0944"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0944 0 0 -0.1012"/>
        <site name="toe_fr" class="toe" pos="0 0 -0.1012"/>
      </body>
      <!-- middle left leg -->
      <body name="leg_ml" pos="0 0.08 0">
        <joint name="hip_ml" class="hip"/>
        <inertial pos="0.0322 0 -0.0506" mass="0.02592" diaginertia="1.57e-5 3.124e-5 1.57e-5"/>
        <geom class="leg_visual" mesh="c_leg"/>
        <geom class="leg_segment" fromto="0 0 0 0.0253 0 -0.0068"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0068 0.0438 0 -0.0253"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0253 0.0506 0 -0.0506"/>
        <geom class="leg_segment" fromto="0.0506 0 -0.0506 0.0438 0 -0.0759"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0759 0.0253 0 -0.0944"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0944 0 0 -0.1012"/>
        <site name="toe_ml" class="toe" pos="0 0 -0.1012"/>
      </body>
      <!-- middle right leg -->
      <body name="leg_mr" pos="0 -0.08 0">
        <joint name="hip_mr" class="hip"/>
        <inertial pos="0.0322 0 -0.0506" mass="0.02592" diaginertia="1.57e-5 3.124e-5 1.57e-5"/>
        <geom class="leg_visual" mesh="c_leg"/>
        <geom class="leg_segment" fromto="0 0 0 0.0253 0 -0.0068"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0068 0.0438 0 -0.0253"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0253 0.0506 0 -0.0506"/>
        <geom class="leg_segment" fromto="0.0506 0 -0.0506 0.0438 0 -0.0759"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0759 0.0253 0 -0.0944"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0944 0 0 -0.1012"/>
        <site name="toe_mr" class="toe" pos="0 0 -0.1012"/>
      </body>
      <!-- rear left leg -->
      <body name="leg_rl" pos="-0.125 0.08 0">
        <joint name="hip_rl" class="hip"/>
        <inertial pos="0.0322 0 -0.0506" mass="0.02592" diaginertia="1.57e-5 3.124e-5 1.57e-5"/>
        <geom class="leg_visual" mesh="c_leg"/>
        <geom class="leg_segment" fromto="0 0 0 0.0253 0 -0.0068"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0068 0.0438 0 -0.0253"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0253 0.0506 0 -0.0506"/>
        <geom class="leg_segment" fromto="0.0506 0 -0.0506 0.0438 0 -0.0759"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0759 0.0253 0 -0.0944"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0944 0 0 -0.1012"/>
        <site name="toe_rl" class="toe" pos="0 0 -0.1012"/>
      </body>
      <!-- rear right leg -->
      <body name="leg_rr" pos="-0.125 -0.08 0">
        <joint name="hip_rr" class="hip"/>
        <inertial pos="0.0322 0 -0.0506" mass="0.02592" diaginertia="1.57e-5 3.124e-5 1.57e-5"/>
        <geom class="leg_visual" mesh="c_leg"/>
        <geom class="leg_segment" fromto="0 0 0 0.0253 0 -0.0068"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0068 0.0438 0 -0.0253"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0253 0.0506 0 -0.0506"/>
        <geom class="leg_segment" fromto="0.0506 0 -0.0506 0.0438 0 -0.0759"/>
        <geom class="leg_segment" fromto="0.0438 0 -0.0759 0.0253 0 -0.0944"/>
        <geom class="leg_segment" fromto="0.0253 0 -0.0944 0 0 -0.1012"/>
        <site name="toe_rr" class="toe" pos="0 0 -0.1012"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <intvelocity name="hip_fl_pos" class="hip_pos" joint="hip_fl"/>
    <intvelocity name="hip_fr_pos" class="hip_pos" joint="hip_fr"/>
    <intvelocity name="hip_ml_pos" class="hip_pos" joint="hip_ml"/>
    <intvelocity name="hip_mr_pos" class="hip_pos" joint="hip_mr"/>
    <intvelocity name="hip_rl_pos" class="hip_pos" joint="hip_rl"/>
    <intvelocity name="hip_rr_pos" class="hip_pos" joint="hip_rr"/>
    <velocity name="hip_fl_vel" class="hip_vel" joint="hip_fl"/>
    <velocity name="hip_fr_vel" class="hip_vel" joint="hip_fr"/>
    <velocity name="hip_ml_vel" class="hip_vel" joint="hip_ml"/>
    <velocity name="hip_mr_vel" class="hip_vel" joint="hip_mr"/>
    <velocity name="hip_rl_vel" class="hip_vel" joint="hip_rl"/>
    <velocity name="hip_rr_vel" class="hip_vel" joint="hip_rr"/>
  </actuator>

  <sensor>
    <framepos name="body_pos" objtype="body" objname="torso"/>
    <framequat name="body_quat" objtype="body" objname="torso"/>
    <framelinvel name="body_linvel" objtype="body" objname="torso"/>
    <gyro name="body_gyro" site="imu"/>
    <accelerometer name="body_accel" site="imu"/>
    <jointpos name="hip_fl_angle" joint="hip_fl"/>
    <jointpos name="hip_fr_angle" joint="hip_fr"/>
    <jointpos name="hip_ml_angle" joint="hip_ml"/>
    <jointpos name="hip_mr_angle" joint="hip_mr"/>
    <jointpos name="hip_rl_angle" joint="hip_rl"/>
    <jointpos name="hip_rr_angle" joint="hip_rr"/>
    <jointvel name="hip_fl_speed" joint="hip_fl"/>
    <jointvel name="hip_fr_speed" joint="hip_fr"/>
    <jointvel name="hip_ml_speed" joint="hip_ml"/>
    <jointvel name="hip_mr_speed" joint="hip_mr"/>
    <jointvel name="hip_rl_speed" joint="hip_rl"/>
    <jointvel name="hip_rr_speed" joint="hip_rr"/>
    <contact name="contact_fl" body1="leg_fl" data="found"/>
    <contact name="contact_fr" body1="leg_fr" data="found"/>
    <contact name="contact_ml" body1="leg_ml" data="found"/>
    <contact name="contact_mr" body1="leg_mr" data="found"/>
    <contact name="contact_rl" body1="leg_rl" data="found"/>
    <contact name="contact_rr" body1="leg_rr" data="found"/>
  </sensor>

  <keyframe>
    <!-- Standing on all six toes, legs straight down, everything at rest. -->
    <key name="stand" qpos="0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
