<!--
  Madagascar hissing cockroach (Gromphadorhina portentosa) with an electronic backpack.
  Units: SI (m, kg, s, rad). See README.md for the source or reason of every number.
  Naming pattern: legs are {L,R}{1,2,3} (1 front, 2 middle, 3 hind);
  bodies {leg}_{coxa,femur,tibia}; joints/actuators {leg}_{coxa_yaw,femur_pitch,tibia_pitch};
  feet {leg}_foot (geom), {leg}_foot_touch (site and sensor).
-->
<mujoco model="cockroach">
  <compiler angle="degree" autolimits="true"/>

  <default>
    <default class="cockroach">
      <geom contype="2" conaffinity="3" group="2" friction="0.5 0.005 0.0001"
            solref="0.004 1" solimp="0.9 0.95 0.001"/>
      <site group="4"/>
      <default class="body_collision">
        <geom type="ellipsoid" rgba="0.35 0.2 0.1 1"/>
      </default>
      <default class="leg">
        <!-- armature: the isolated leg's passive response of Dudek & Full 2007 (README, "Legs") -->
        <joint type="hinge" armature="2.5e-7" damping="1e-4" limited="true"/>
        <geom type="capsule" size="0.0006" contype="0" conaffinity="0" group="1"
              rgba="0.3 0.15 0.08 1"/>
        <intvelocity kp="0.01" inheritrange="1"/>
        <default class="coxa_yaw">
          <joint axis="0 0 1" range="-60 60" armature="3.75e-7"/>
          <intvelocity kp="0.015"/>
        </default>
        <default class="femur_pitch">
          <joint axis="0 -1 0" range="-40 70"/>
        </default>
        <default class="tibia_pitch">
          <joint axis="0 -1 0" range="-80 80"/>
        </default>
        <default class="foot">
          <geom type="sphere" size="0.0012" contype="2" conaffinity="3" group="2"
                friction="1.0 0.005 0.0001" condim="3" solref="0.01 1" rgba="0.2 0.1 0.05 1"/>
          <site type="sphere" size="0.0016"/>
        </default>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1" mass="0"/>
      </default>
      <default class="antenna">
        <site type="capsule" size="0.0003" rgba="0.25 0.12 0.05 1" group="1"/>
      </default>
      <default class="cercus">
        <site type="capsule" size="0.0005" rgba="0.9 0.8 0.1 1" group="1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="thorax" pos="0 0 0.0113" childclass="cockroach">
      <freejoint name="root"/>
      <geom name="thorax" class="body_collision" size="0.011 0.011 0.005" mass="0.0016"/>
      <geom name="head" class="body_collision" pos="0.0145 0 -0.001" size="0.0042 0.0062 0.0038"
            mass="0.0004"/>
      <geom name="abdomen" class="body_collision" pos="-0.027 0 -0.0015"
            size="0.017 0.0125 0.0052" mass="0.0034"/>
      <!-- Antennae (visual) and their wall/obstacle sensing rays (rangefinders along site z). -->
      <site name="antenna_left_visual" class="antenna" fromto="0.017 0.003 0.001 0.040 0.016 0.002"/>
      <site name="antenna_right_visual" class="antenna"
            fromto="0.017 -0.003 0.001 0.040 -0.016 0.002"/>
      <site name="antenna_left" pos="0.0175 0.003 0.001" zaxis="0.87 0.5 0"/>
      <site name="antenna_right" pos="0.0175 -0.003 0.001" zaxis="0.87 -0.5 0"/>
      <!-- Mouthparts/palps probe the ground ahead at low height: a ray along +x 6 mm above ground. -->
      <site name="palp" pos="0.0185 0 -0.0053" zaxis="1 0 0"/>
      <!-- Cerci: the two rear sensory appendages, the stimulation targets. -->
      <site name="cercus_left" class="cercus" fromto="-0.043 0.004 -0.001 -0.049 0.007 0.000"/>
      <site name="cercus_right" class="cercus" fromto="-0.043 -0.004 -0.001 -0.049 -0.007 0.000"/>

      <body name="backpack" pos="-0.002 0 0.0080">
        <geom name="backpack" type="box" size="0.008 0.007 0.003" mass="0.003"
              rgba="0.1 0.4 0.1 1"/>
        <site name="imu" pos="0 0 0" size="0.001"/>
        <!-- Forward-looking thermopile camera, ~20 mm above the ground, 90 x 90 deg.
             MuJoCo cameras look along their -z; image right = body -y, image up = body +z. -->
        <camera name="thermal_camera" pos="0.0085 0 0.0005" xyaxes="0 -1 0 0 0 1" fovy="90"
                resolution="32 32"/>
      </body>

      <body name="L1_coxa" pos="0.006 0.006 -0.002" euler="0 0 50">
        <joint name="L1_coxa_yaw" class="coxa_yaw"/>
        <geom class="leg" fromto="0 0 0 0.003 0 -0.002" mass="1e-5"/>
        <body name="L1_femur" pos="0.003 0 -0.002">
          <joint name="L1_femur_pitch" class="femur_pitch"/>
          <geom class="leg" fromto="0 0 0 0.008 0 0.004" mass="4e-5"/>
          <body name="L1_tibia" pos="0.008 0 0.004">
            <joint name="L1_tibia_pitch" class="tibia_pitch"/>
            <geom class="leg" fromto="0 0 0 0.008 0 -0.0097" mass="4e-5"/>
            <geom name="L1_foot" class="foot" pos="0.008 0 -0.0097" mass="5e-6"/>
            <site name="L1_foot_touch" class="foot" pos="0.008 0 -0.0097"/>
          </body>
        </body>
      </body>
      <body name="L2_coxa" pos="-0.002 0.0065 -0.002" euler="0 0 100">
        <joint name="L2_coxa_yaw" class="coxa_yaw"/>
        <geom class="leg" fromto="0 0 0 0.003 0 -0.002" mass="1e-5"/>
        <body name="L2_femur" pos="0.003 0 -0.002">
          <joint name="L2_femur_pitch" class="femur_pitch"/>
          <geom class="leg" fromto="0 0 0 0.008 0 0.004" mass="4e-5"/>
          <body name="L2_tibia" pos="0.008 0 0.004">
            <joint name="L2_tibia_pitch" class="tibia_pitch"/>
            <geom class="leg" fromto="0 0 0 0.008 0 -0.0097" mass="4e-5"/>
            <geom name="L2_foot" class="foot" pos="0.008 0 -0.0097" mass="5e-6"/>
            <site name="L2_foot_touch" class="foot" pos="0.008 0 -0.0097"/>
          </body>
        </body>
      </body>
      <body name="L3_coxa" pos="-0.010 0.006 -0.002" euler="0 0 135">
        <joint name="L3_coxa_yaw" class="coxa_yaw"/>
        <geom class="leg" fromto="0 0 0 0.003 0 -0.002" mass="1e-5"/>
        <body name="L3_femur" pos="0.003 0 -0.002">
          <joint name="L3_femur_pitch" class="femur_pitch"/>
          <geom class="leg" fromto="0 0 0 0.008 0 0.004" mass="4e-5"/>
          <body name="L3_tibia" pos="0.008 0 0.004">
            <joint name="L3_tibia_pitch" class="tibia_pitch"/>
            <geom class="leg" fromto="0 0 0 0.008 0 -0.0097" mass="4e-5"/>
            <geom name="L3_foot" class="foot" pos="0.008 0 -0.0097" mass="5e-6"/>
            <site name="L3_foot_touch" class="foot" pos="0.008 0 -0.0097"/>
          </body>
        </body>
      </body>
      <body name="R1_coxa" pos="0.006 -0.006 -0.002" euler="0 0 -50">
        <joint name="R1_coxa_yaw" class="coxa_yaw"/>
        <geom class="leg" fromto="0 0 0 0.003 0 -0.002" mass="1e-5"/>
        <body name="R1_femur" pos="0.003 0 -0.002">
          <joint name="R1_femur_pitch" class="femur_pitch"/>
          <geom class="leg" fromto="0 0 0 0.008 0 0.004" mass="4e-5"/>
          <body name="R1_tibia" pos="0.008 0 0.004">
            <joint name="R1_tibia_pitch" class="tibia_pitch"/>
            <geom class="leg" fromto="0 0 0 0.008 0 -0.0097" mass="4e-5"/>
            <geom name="R1_foot" class="foot" pos="0.008 0 -0.0097" mass="5e-6"/>
            <site name="R1_foot_touch" class="foot" pos="0.008 0 -0.0097"/>
          </body>
        </body>
      </body>
      <body name="R2_coxa" pos="-0.002 -0.0065 -0.002" euler="0 0 -100">
        <joint name="R2_coxa_yaw" class="coxa_yaw"/>
        <geom class="leg" fromto="0 0 0 0.003 0 -0.002" mass="1e-5"/>
        <body name="R2_femur" pos="0.003 0 -0.002">
          <joint name="R2_femur_pitch" class="femur_pitch"/>
          <geom class="leg" fromto="0 0 0 0.008 0 0.004" mass="4e-5"/>
          <body name="R2_tibia" pos="0.008 0 0.004">
            <joint name="R2_tibia_pitch" class="tibia_pitch"/>
            <geom class="leg" fromto="0 0 0 0.008 0 -0.0097" mass="4e-5"/>
            <geom name="R2_foot" class="foot" pos="0.008 0 -0.0097" mass="5e-6"/>
            <site name="R2_foot_touch" class="foot" pos="0.008 0 -0.0097"/>
          </body>
        </body>
      </body>
      <body name="R3_coxa" pos="-0.010 -0.006 -0.002" euler="0 0 -135">
        <joint name="R3_coxa_yaw" class="coxa_yaw"/>
        <geom class="leg" fromto="0 0 0 0.003 0 -0.002" mass="1e-5"/>
        <body name="R3_femur" pos="0.003 0 -0.002">
          <joint name="R3_femur_pitch" class="femur_pitch"/>
          <geom class="leg" fromto="0 0 0 0.008 0 0.004" mass="4e-5"/>
          <body name="R3_tibia" pos="0.008 0 0.004">
            <joint name="R3_tibia_pitch" class="tibia_pitch"/>
            <geom class="leg" fromto="0 0 0 0.008 0 -0.0097" mass="4e-5"/>
            <geom name="R3_foot" class="foot" pos="0.008 0 -0.0097" mass="5e-6"/>
            <site name="R3_foot_touch" class="foot" pos="0.008 0 -0.0097"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Insect geoms (contype 2, conaffinity 3) collide with the world (1 / 2) and with other
       insects' geoms (2 & 3), so an insect's own colliding bodies (thorax with head and
       abdomen, backpack, the six tibiae with their feet) are excluded pairwise here: one
       insect never collides with itself, as before. See README.md, "Contacts". -->
  <contact>
    <exclude body1="thorax" body2="backpack"/>
    <exclude body1="thorax" body2="L1_tibia"/>
    <exclude body1="thorax" body2="L2_tibia"/>
    <exclude body1="thorax" body2="L3_tibia"/>
    <exclude body1="thorax" body2="R1_tibia"/>
    <exclude body1="thorax" body2="R2_tibia"/>
    <exclude body1="thorax" body2="R3_tibia"/>
    <exclude body1="backpack" body2="L1_tibia"/>
    <exclude body1="backpack" body2="L2_tibia"/>
    <exclude body1="backpack" body2="L3_tibia"/>
    <exclude body1="backpack" body2="R1_tibia"/>
    <exclude body1="backpack" body2="R2_tibia"/>
    <exclude body1="backpack" body2="R3_tibia"/>
    <exclude body1="L1_tibia" body2="L2_tibia"/>
    <exclude body1="L1_tibia" body2="L3_tibia"/>
    <exclude body1="L1_tibia" body2="R1_tibia"/>
    <exclude body1="L1_tibia" body2="R2_tibia"/>
    <exclude body1="L1_tibia" body2="R3_tibia"/>
    <exclude body1="L2_tibia" body2="L3_tibia"/>
    <exclude body1="L2_tibia" body2="R1_tibia"/>
    <exclude body1="L2_tibia" body2="R2_tibia"/>
    <exclude body1="L2_tibia" body2="R3_tibia"/>
    <exclude body1="L3_tibia" body2="R1_tibia"/>
    <exclude body1="L3_tibia" body2="R2_tibia"/>
    <exclude body1="L3_tibia" body2="R3_tibia"/>
    <exclude body1="R1_tibia" body2="R2_tibia"/>
    <exclude body1="R1_tibia" body2="R3_tibia"/>
    <exclude body1="R2_tibia" body2="R3_tibia"/>
  </contact>

  <actuator>
    <intvelocity name="L1_coxa_yaw" joint="L1_coxa_yaw" class="coxa_yaw"/>
    <intvelocity name="L1_femur_pitch" joint="L1_femur_pitch" class="femur_pitch"/>
    <intvelocity name="L1_tibia_pitch" joint="L1_tibia_pitch" class="tibia_pitch"/>
    <intvelocity name="L2_coxa_yaw" joint="L2_coxa_yaw" class="coxa_yaw"/>
    <intvelocity name="L2_femur_pitch" joint="L2_femur_pitch" class="femur_pitch"/>
    <intvelocity name="L2_tibia_pitch" joint="L2_tibia_pitch" class="tibia_pitch"/>
    <intvelocity name="L3_coxa_yaw" joint="L3_coxa_yaw" class="coxa_yaw"/>
    <intvelocity name="L3_femur_pitch" joint="L3_femur_pitch" class="femur_pitch"/>
    <intvelocity name="L3_tibia_pitch" joint="L3_tibia_pitch" class="tibia_pitch"/>
    <intvelocity name="R1_coxa_yaw" joint="R1_coxa_yaw" class="coxa_yaw"/>
    <intvelocity name="R1_femur_pitch" joint="R1_femur_pitch" class="femur_pitch"/>
    <intvelocity name="R1_tibia_pitch" joint="R1_tibia_pitch" class="tibia_pitch"/>
    <intvelocity name="R2_coxa_yaw" joint="R2_coxa_yaw" class="coxa_yaw"/>
    <intvelocity name="R2_femur_pitch" joint="R2_femur_pitch" class="femur_pitch"/>
    <intvelocity name="R2_tibia_pitch" joint="R2_tibia_pitch" class="tibia_pitch"/>
    <intvelocity name="R3_coxa_yaw" joint="R3_coxa_yaw" class="coxa_yaw"/>
    <intvelocity name="R3_femur_pitch" joint="R3_femur_pitch" class="femur_pitch"/>
    <intvelocity name="R3_tibia_pitch" joint="R3_tibia_pitch" class="tibia_pitch"/>
  </actuator>

  <sensor>
    <accelerometer name="imu_accel" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <!-- Ground truth for studies only (never seen by the backpack): the IMU site's linear
         acceleration in the world frame (MuJoCo includes gravity's reaction: +9.81 m/s^2 up at rest). -->
    <framelinacc name="imu_true_linacc" objtype="site" objname="imu"/>
    <rangefinder name="antenna_left" site="antenna_left" cutoff="0.1"/>
    <rangefinder name="antenna_right" site="antenna_right" cutoff="0.1"/>
    <rangefinder name="palp" site="palp" cutoff="0.1"/>
    <touch name="L1_foot_touch" site="L1_foot_touch"/>
    <touch name="L2_foot_touch" site="L2_foot_touch"/>
    <touch name="L3_foot_touch" site="L3_foot_touch"/>
    <touch name="R1_foot_touch" site="R1_foot_touch"/>
    <touch name="R2_foot_touch" site="R2_foot_touch"/>
    <touch name="R3_foot_touch" site="R3_foot_touch"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0.0113 1 0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0"
         ctrl="0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0"/>
  </keyframe>
</mujoco>
