<!--
  THOR-like series-elastic humanoid (Hopkins et al. 2015, Sec. 5): 30 actuated hinges + floating pelvis.
  Read by MuJoCo and by pinocchio.buildModelFromMJCF; keep both working (see docs/robot_model.md).
  Rules kept so the two libraries agree:
    * one joint per body (pinocchio merges several joints of one body into a composite joint);
    * every body has an explicit <inertial> (pinocchio ignores the mass of contype=conaffinity=0 geoms);
      the comment next to each inertial names the solid whose formula gave the inertia;
    * angles in radians; joint order in the tree = thor_wbc.robot.JOINT_NAMES.
  Contact: 4 spheres (r = 5 mm) per sole whose lowest points are the corner sites. The geoms above the
  knees (class shell) touch the ground only, never each other, so a fallen robot lies on the floor
  instead of sinking through it; shins, ankles and feet are visual only (contype = conaffinity = 0),
  so that standing and stepping the soles' corners are the only contacts.
-->
<mujoco model="thor">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast" cone="pyramidal"/>
  <size memory="4M"/>

  <default>
    <joint limited="true"/>
    <default class="sea">
      <!-- legs: linear SEAs; small rigid-side armature and damping (the motor inertia sits behind the spring) -->
      <joint armature="0.01" damping="0.1"/>
    </default>
    <default class="rot">
      <!-- upper body: stiff rotary actuators -->
      <joint armature="0.005" damping="0.1"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" rgba="0.45 0.5 0.6 1"/>
    </default>
    <default class="shell">
      <!-- touches the ground (floor conaffinity 2), not the robot: contype 2 & conaffinity 0 -->
      <geom contype="2" conaffinity="0" condim="3" group="1" rgba="0.45 0.5 0.6 1"/>
    </default>
    <default class="corner">
      <geom type="sphere" size="0.005" contype="2" conaffinity="0" condim="3" friction="1 0.005 0.0001"
            group="2" rgba="0.9 0.2 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="2" rgba="0.8 0.8 0.8 1"/>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <body name="pelvis" pos="0 0 1.0">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="9.5" diaginertia="0.0823333 0.0459167 0.0877167"/>  <!-- box 0.18x0.28x0.16 -->
      <geom class="shell" type="box" size="0.09 0.14 0.08"/>
      <site name="imu" size="0.01"/>
      <body name="l_hip_yaw_link" pos="0 0.1 -0.05">
        <joint name="l_hip_yaw" class="sea" axis="0 0 1" range="-0.6 0.6" actuatorfrcrange="-89 89"/>
        <inertial pos="0 0 -0.025" mass="0.6" diaginertia="0.0005 0.0005 0.00064"/>  <!-- box 0.08x0.08x0.06 -->
        <geom class="shell" type="box" size="0.04 0.04 0.03" pos="0 0 -0.025"/>
        <body name="l_hip_roll_link" pos="0 0 -0.05">
          <joint name="l_hip_roll" class="sea" axis="1 0 0" range="-0.35 0.6" actuatorfrcrange="-311 311"/>
          <inertial pos="0 0 0" mass="0.6" diaginertia="0.00064 0.00064 0.00064"/>  <!-- box 0.08x0.08x0.08 -->
          <geom class="shell" type="box" size="0.04 0.04 0.04"/>
          <body name="l_thigh">
            <joint name="l_hip_pitch" class="sea" axis="0 1 0" range="-1.75 0.55" actuatorfrcrange="-120 120"/>
            <inertial pos="0 0 -0.18" mass="6.5" diaginertia="0.1014 0.1014 0.0117"/>  <!-- cylinder r=0.06 l=0.42 -->
            <geom class="shell" type="capsule" size="0.055" fromto="0 0 0 0 0 -0.42"/>
            <body name="l_shin" pos="0 0 -0.42">
              <joint name="l_knee_pitch" class="sea" axis="0 1 0" range="0 2.2" actuatorfrcrange="-120 120"/>
              <inertial pos="0 0 -0.17" mass="4" diaginertia="0.0613 0.0613 0.005"/>  <!-- cylinder r=0.05 l=0.42 -->
              <geom class="visual" type="capsule" size="0.045" fromto="0 0 0 0 0 -0.42"/>
              <body name="l_ankle_pitch_link" pos="0 0 -0.42">
                <joint name="l_ankle_pitch" class="sea" axis="0 1 0" range="-0.35 0.7" actuatorfrcrange="-180 180"/>
                <inertial pos="0 0 0" mass="0.4" diaginertia="0.00024 0.00024 0.00024"/>  <!-- box 0.06x0.06x0.06 -->
                <geom class="visual" type="box" size="0.03 0.03 0.03"/>
                <body name="l_foot">
                  <joint name="l_ankle_roll" class="sea" axis="1 0 0" range="-0.35 0.35" actuatorfrcrange="-180 180"/>
                  <inertial pos="0.01 0 -0.02" mass="1" diaginertia="0.000666667 0.000966667 0.00136667"/>  <!-- box 0.10x0.08x0.04 -->
                  <geom class="visual" type="box" size="0.05 0.04 0.02" pos="0.01 0 -0.02"/>
                  <body name="l_sole" pos="0 0 -0.04">
                    <inertial pos="0.025 0 -0.02" mass="0.5" diaginertia="0.000717708 0.00267083 0.00325521"/>  <!-- box 0.25x0.125x0.04 -->
                    <geom class="visual" type="box" size="0.125 0.0625 0.02" pos="0.025 0 -0.02"/>
                    <site name="l_ft" size="0.01"/>
                    <site name="l_sole_center" pos="0.025 0 -0.04" size="0.01"/>
                    <site name="l_toe_outer" pos="0.15 0.0625 -0.04" size="0.005"/>
                    <site name="l_toe_inner" pos="0.15 -0.0625 -0.04" size="0.005"/>
                    <site name="l_heel_outer" pos="-0.1 0.0625 -0.04" size="0.005"/>
                    <site name="l_heel_inner" pos="-0.1 -0.0625 -0.04" size="0.005"/>
                    <geom name="l_toe_outer" class="corner" pos="0.15 0.0625 -0.035"/>
                    <geom name="l_toe_inner" class="corner" pos="0.15 -0.0625 -0.035"/>
                    <geom name="l_heel_outer" class="corner" pos="-0.1 0.0625 -0.035"/>
                    <geom name="l_heel_inner" class="corner" pos="-0.1 -0.0625 -0.035"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_hip_yaw_link" pos="0 -0.1 -0.05">
        <joint name="r_hip_yaw" class="sea" axis="0 0 1" range="-0.6 0.6" actuatorfrcrange="-89 89"/>
        <inertial pos="0 0 -0.025" mass="0.6" diaginertia="0.0005 0.0005 0.00064"/>  <!-- box 0.08x0.08x0.06 -->
        <geom class="shell" type="box" size="0.04 0.04 0.03" pos="0 0 -0.025"/>
        <body name="r_hip_roll_link" pos="0 0 -0.05">
          <joint name="r_hip_roll" class="sea" axis="1 0 0" range="-0.6 0.35" actuatorfrcrange="-311 311"/>
          <inertial pos="0 0 0" mass="0.6" diaginertia="0.00064 0.00064 0.00064"/>  <!-- box 0.08x0.08x0.08 -->
          <geom class="shell" type="box" size="0.04 0.04 0.04"/>
          <body name="r_thigh">
            <joint name="r_hip_pitch" class="sea" axis="0 1 0" range="-1.75 0.55" actuatorfrcrange="-120 120"/>
            <inertial pos="0 0 -0.18" mass="6.5" diaginertia="0.1014 0.1014 0.0117"/>  <!-- cylinder r=0.06 l=0.42 -->
            <geom class="shell" type="capsule" size="0.055" fromto="0 0 0 0 0 -0.42"/>
            <body name="r_shin" pos="0 0 -0.42">
              <joint name="r_knee_pitch" class="sea" axis="0 1 0" range="0 2.2" actuatorfrcrange="-120 120"/>
              <inertial pos="0 0 -0.17" mass="4" diaginertia="0.0613 0.0613 0.005"/>  <!-- cylinder r=0.05 l=0.42 -->
              <geom class="visual" type="capsule" size="0.045" fromto="0 0 0 0 0 -0.42"/>
              <body name="r_ankle_pitch_link" pos="0 0 -0.42">
                <joint name="r_ankle_pitch" class="sea" axis="0 1 0" range="-0.35 0.7" actuatorfrcrange="-180 180"/>
                <inertial pos="0 0 0" mass="0.4" diaginertia="0.00024 0.00024 0.00024"/>  <!-- box 0.06x0.06x0.06 -->
                <geom class="visual" type="box" size="0.03 0.03 0.03"/>
                <body name="r_foot">
                  <joint name="r_ankle_roll" class="sea" axis="1 0 0" range="-0.35 0.35" actuatorfrcrange="-180 180"/>
                  <inertial pos="0.01 0 -0.02" mass="1" diaginertia="0.000666667 0.000966667 0.00136667"/>  <!-- box 0.10x0.08x0.04 -->
                  <geom class="visual" type="box" size="0.05 0.04 0.02" pos="0.01 0 -0.02"/>
                  <body name="r_sole" pos="0 0 -0.04">
                    <inertial pos="0.025 0 -0.02" mass="0.5" diaginertia="0.000717708 0.00267083 0.00325521"/>  <!-- box 0.25x0.125x0.04 -->
                    <geom class="visual" type="box" size="0.125 0.0625 0.02" pos="0.025 0 -0.02"/>
                    <site name="r_ft" size="0.01"/>
                    <site name="r_sole_center" pos="0.025 0 -0.04" size="0.01"/>
                    <site name="r_toe_outer" pos="0.15 -0.0625 -0.04" size="0.005"/>
                    <site name="r_toe_inner" pos="0.15 0.0625 -0.04" size="0.005"/>
                    <site name="r_heel_outer" pos="-0.1 -0.0625 -0.04" size="0.005"/>
                    <site name="r_heel_inner" pos="-0.1 0.0625 -0.04" size="0.005"/>
                    <geom name="r_toe_outer" class="corner" pos="0.15 -0.0625 -0.035"/>
                    <geom name="r_toe_inner" class="corner" pos="0.15 0.0625 -0.035"/>
                    <geom name="r_heel_outer" class="corner" pos="-0.1 -0.0625 -0.035"/>
                    <geom name="r_heel_inner" class="corner" pos="-0.1 0.0625 -0.035"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="waist_yaw_link" pos="0 0 0.1">
        <joint name="waist_yaw" class="rot" axis="0 0 1" range="-1 1" actuatorfrcrange="-150 150"/>
        <inertial pos="0 0 0.02" mass="1" diaginertia="0.00166667 0.00166667 0.00166667"/>  <!-- box 0.1x0.1x0.1 -->
        <body name="torso" pos="0 0 0.05">
          <joint name="waist_pitch" class="rot" axis="0 1 0" range="-0.3 0.9" actuatorfrcrange="-150 150"/>
          <inertial pos="0 0 0.17" mass="11" diaginertia="0.212667 0.155467 0.130533"/>  <!-- box 0.2x0.32x0.36 -->
          <geom class="shell" type="box" size="0.1 0.16 0.18" pos="0 0 0.19"/>
          <body name="l_shoulder_pitch_link" pos="0 0.2 0.33">
            <joint name="l_shoulder_pitch" class="rot" axis="0 1 0" range="-3 1" actuatorfrcrange="-80 80"/>
            <inertial pos="0 0 0" mass="0.5" diaginertia="0.000533333 0.000533333 0.000533333"/>  <!-- box 0.08x0.08x0.08 -->
            <geom class="shell" type="sphere" size="0.045"/>
            <body name="l_shoulder_roll_link">
              <joint name="l_shoulder_roll" class="rot" axis="1 0 0" range="-0.3 2.8" actuatorfrcrange="-80 80"/>
              <inertial pos="0 0 -0.03" mass="0.5" diaginertia="0.000416667 0.000416667 0.000533333"/>  <!-- box 0.08x0.08x0.06 -->
              <body name="l_upper_arm" pos="0 0 -0.06">
                <joint name="l_shoulder_yaw" class="rot" axis="0 0 1" range="-2 2" actuatorfrcrange="-80 80"/>
                <inertial pos="0 0 -0.11" mass="1.5" diaginertia="0.00680937 0.00680937 0.00151875"/>  <!-- cylinder r=0.045 l=0.22 -->
                <geom class="shell" type="capsule" size="0.04" fromto="0 0 0 0 0 -0.22"/>
                <body name="l_forearm" pos="0 0 -0.22">
                  <joint name="l_elbow_pitch" class="rot" axis="0 1 0" range="-2.4 0" actuatorfrcrange="-60 60"/>
                  <inertial pos="0 0 -0.12" mass="1" diaginertia="0.0052 0.0052 0.0008"/>  <!-- cylinder r=0.04 l=0.24 -->
                  <geom class="shell" type="capsule" size="0.035" fromto="0 0 0 0 0 -0.24"/>
                  <body name="l_wrist_yaw_link" pos="0 0 -0.24">
                    <joint name="l_wrist_yaw" class="rot" axis="0 0 1" range="-2.5 2.5" actuatorfrcrange="-20 20"/>
                    <inertial pos="0 0 -0.02" mass="0.3" diaginertia="0.0001025 0.0001025 0.000125"/>  <!-- box 0.05x0.05x0.04 -->
                    <body name="l_wrist_roll_link" pos="0 0 -0.04">
                      <joint name="l_wrist_roll" class="rot" axis="1 0 0" range="-1.2 1.2" actuatorfrcrange="-20 20"/>
                      <inertial pos="0 0 0" mass="0.3" diaginertia="0.000125 0.000125 0.000125"/>  <!-- box 0.05x0.05x0.05 -->
                      <geom class="shell" type="sphere" size="0.03"/>
                      <body name="l_hand">
                        <joint name="l_wrist_pitch" class="rot" axis="0 1 0" range="-1.2 1.2" actuatorfrcrange="-20 20"/>
                        <inertial pos="0 0 -0.07" mass="0.5" diaginertia="0.000866667 0.000666667 0.000333333"/>  <!-- box 0.04x0.08x0.12 -->
                        <geom class="shell" type="box" size="0.02 0.04 0.06" pos="0 0 -0.07"/>
                        <site name="l_hand" pos="0 0 -0.08" size="0.01"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
          <body name="r_shoulder_pitch_link" pos="0 -0.2 0.33">
            <joint name="r_shoulder_pitch" class="rot" axis="0 1 0" range="-3 1" actuatorfrcrange="-80 80"/>
            <inertial pos="0 0 0" mass="0.5" diaginertia="0.000533333 0.000533333 0.000533333"/>  <!-- box 0.08x0.08x0.08 -->
            <geom class="shell" type="sphere" size="0.045"/>
            <body name="r_shoulder_roll_link">
              <joint name="r_shoulder_roll" class="rot" axis="1 0 0" range="-2.8 0.3" actuatorfrcrange="-80 80"/>
              <inertial pos="0 0 -0.03" mass="0.5" diaginertia="0.000416667 0.000416667 0.000533333"/>  <!-- box 0.08x0.08x0.06 -->
              <body name="r_upper_arm" pos="0 0 -0.06">
                <joint name="r_shoulder_yaw" class="rot" axis="0 0 1" range="-2 2" actuatorfrcrange="-80 80"/>
                <inertial pos="0 0 -0.11" mass="1.5" diaginertia="0.00680937 0.00680937 0.00151875"/>  <!-- cylinder r=0.045 l=0.22 -->
                <geom class="shell" type="capsule" size="0.04" fromto="0 0 0 0 0 -0.22"/>
                <body name="r_forearm" pos="0 0 -0.22">
                  <joint name="r_elbow_pitch" class="rot" axis="0 1 0" range="-2.4 0" actuatorfrcrange="-60 60"/>
                  <inertial pos="0 0 -0.12" mass="1" diaginertia="0.0052 0.0052 0.0008"/>  <!-- cylinder r=0.04 l=0.24 -->
                  <geom class="shell" type="capsule" size="0.035" fromto="0 0 0 0 0 -0.24"/>
                  <body name="r_wrist_yaw_link" pos="0 0 -0.24">
                    <joint name="r_wrist_yaw" class="rot" axis="0 0 1" range="-2.5 2.5" actuatorfrcrange="-20 20"/>
                    <inertial pos="0 0 -0.02" mass="0.3" diaginertia="0.0001025 0.0001025 0.000125"/>  <!-- box 0.05x0.05x0.04 -->
                    <body name="r_wrist_roll_link" pos="0 0 -0.04">
                      <joint name="r_wrist_roll" class="rot" axis="1 0 0" range="-1.2 1.2" actuatorfrcrange="-20 20"/>
                      <inertial pos="0 0 0" mass="0.3" diaginertia="0.000125 0.000125 0.000125"/>  <!-- box 0.05x0.05x0.05 -->
                      <geom class="shell" type="sphere" size="0.03"/>
                      <body name="r_hand">
                        <joint name="r_wrist_pitch" class="rot" axis="0 1 0" range="-1.2 1.2" actuatorfrcrange="-20 20"/>
                        <inertial pos="0 0 -0.07" mass="0.5" diaginertia="0.000866667 0.000666667 0.000333333"/>  <!-- box 0.04x0.08x0.12 -->
                        <geom class="shell" type="box" size="0.02 0.04 0.06" pos="0 0 -0.07"/>
                        <site name="r_hand" pos="0 0 -0.08" size="0.01"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
          <body name="neck_yaw_link" pos="0 0 0.38">
            <joint name="neck_yaw" class="rot" axis="0 0 1" range="-1.2 1.2" actuatorfrcrange="-10 10"/>
            <inertial pos="0 0 0.025" mass="0.3" diaginertia="0.00013 0.00013 0.000135"/>  <!-- cylinder r=0.03 l=0.05 -->
            <body name="head" pos="0 0 0.05">
              <joint name="neck_pitch" class="rot" axis="0 1 0" range="-0.5 0.9" actuatorfrcrange="-10 10"/>
              <inertial pos="0 0 0.1" mass="2.2" diaginertia="0.0088 0.0088 0.0088"/>  <!-- sphere r=0.1 -->
              <geom class="shell" type="sphere" size="0.1" pos="0 0 0.1"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="l_hip_yaw" joint="l_hip_yaw" gear="1" ctrlrange="-89 89"/>
    <motor name="l_hip_roll" joint="l_hip_roll" gear="1" ctrlrange="-311 311"/>
    <motor name="l_hip_pitch" joint="l_hip_pitch" gear="1" ctrlrange="-120 120"/>
    <motor name="l_knee_pitch" joint="l_knee_pitch" gear="1" ctrlrange="-120 120"/>
    <motor name="l_ankle_pitch" joint="l_ankle_pitch" gear="1" ctrlrange="-180 180"/>
    <motor name="l_ankle_roll" joint="l_ankle_roll" gear="1" ctrlrange="-180 180"/>
    <motor name="r_hip_yaw" joint="r_hip_yaw" gear="1" ctrlrange="-89 89"/>
    <motor name="r_hip_roll" joint="r_hip_roll" gear="1" ctrlrange="-311 311"/>
    <motor name="r_hip_pitch" joint="r_hip_pitch" gear="1" ctrlrange="-120 120"/>
    <motor name="r_knee_pitch" joint="r_knee_pitch" gear="1" ctrlrange="-120 120"/>
    <motor name="r_ankle_pitch" joint="r_ankle_pitch" gear="1" ctrlrange="-180 180"/>
    <motor name="r_ankle_roll" joint="r_ankle_roll" gear="1" ctrlrange="-180 180"/>
    <motor name="waist_yaw" joint="waist_yaw" gear="1" ctrlrange="-150 150"/>
    <motor name="waist_pitch" joint="waist_pitch" gear="1" ctrlrange="-150 150"/>
    <motor name="l_shoulder_pitch" joint="l_shoulder_pitch" gear="1" ctrlrange="-80 80"/>
    <motor name="l_shoulder_roll" joint="l_shoulder_roll" gear="1" ctrlrange="-80 80"/>
    <motor name="l_shoulder_yaw" joint="l_shoulder_yaw" gear="1" ctrlrange="-80 80"/>
    <motor name="l_elbow_pitch" joint="l_elbow_pitch" gear="1" ctrlrange="-60 60"/>
    <motor name="l_wrist_yaw" joint="l_wrist_yaw" gear="1" ctrlrange="-20 20"/>
    <motor name="l_wrist_roll" joint="l_wrist_roll" gear="1" ctrlrange="-20 20"/>
    <motor name="l_wrist_pitch" joint="l_wrist_pitch" gear="1" ctrlrange="-20 20"/>
    <motor name="r_shoulder_pitch" joint="r_shoulder_pitch" gear="1" ctrlrange="-80 80"/>
    <motor name="r_shoulder_roll" joint="r_shoulder_roll" gear="1" ctrlrange="-80 80"/>
    <motor name="r_shoulder_yaw" joint="r_shoulder_yaw" gear="1" ctrlrange="-80 80"/>
    <motor name="r_elbow_pitch" joint="r_elbow_pitch" gear="1" ctrlrange="-60 60"/>
    <motor name="r_wrist_yaw" joint="r_wrist_yaw" gear="1" ctrlrange="-20 20"/>
    <motor name="r_wrist_roll" joint="r_wrist_roll" gear="1" ctrlrange="-20 20"/>
    <motor name="r_wrist_pitch" joint="r_wrist_pitch" gear="1" ctrlrange="-20 20"/>
    <motor name="neck_yaw" joint="neck_yaw" gear="1" ctrlrange="-10 10"/>
    <motor name="neck_pitch" joint="neck_pitch" gear="1" ctrlrange="-10 10"/>
  </actuator>

  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
    <force name="l_ft_force" site="l_ft"/>
    <torque name="l_ft_torque" site="l_ft"/>
    <force name="r_ft_force" site="r_ft"/>
    <torque name="r_ft_torque" site="r_ft"/>
  </sensor>

  <keyframe>
    <!-- nominal stance: hip pitch -0.21, knee 0.42, ankle pitch -0.21 rad (feet flat), elbows -0.4,
         shoulder roll +-0.15; pelvis height puts the 8 corner sites on the floor (about 1 um deep,
         so that MuJoCo reports the 8 contacts in this state) -->
    <key name="stand" qpos="0 0 1.001545 1 0 0 0 0 0 -0.21 0.42 -0.21 0 0 0 -0.21 0.42 -0.21 0 0 0 0 0.15 0 -0.4 0 0 0 0 -0.15 0 -0.4 0 0 0 0 0"/>
  </keyframe>
</mujoco>
