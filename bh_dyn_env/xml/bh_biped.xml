<!--
  BH biped: a lower-limb biped authored from primitives after the robot described in
  "Multi-Objective Reinforcement Learning for Efficient and Robust Gait Planning in Bipedal Robot"
  (Ma et al.). 18 bodies counting the world: the waist (free joint) and, per leg, a fixed hip
  mount and one body per hinge, in Table II's order: hip roll, hip yaw, hip pitch, knee,
  knee passive, ankle roll, ankle pitch. The robot walks along +y; its right side is +x.

  Sign conventions (both legs): hip and ankle roll positive = abduction (foot outward),
  hip yaw positive = toe out, hip pitch positive = flexion (thigh forward), knee and knee
  passive positive = flexion (shank backward), ankle pitch positive = dorsiflexion (toes up).
  Roll and yaw axes are mirrored on the left leg, so both legs share the same joint ranges.
-->
<mujoco model="bh_biped">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <joint damping="0.01" frictionloss="0.01" armature="0.01" limited="true"/>
    <geom contype="1" conaffinity="0" condim="3" friction="0.9 0.005 0.0001" material="link"/>
    <motor ctrlrange="-1 1" ctrllimited="true"/>
    <default class="knee">
      <!-- The knee link between the two knee hinges is light; the geared motors' reflected
           inertia keeps its mode slow enough for 100 Hz control. The passive knee's spring
           gets damping 1 so that it does not ring. -->
      <joint armature="0.1"/>
    </default>
    <default class="ankle">
      <joint armature="0.1" range="-0.9 0.9"/>
    </default>
    <!-- A leg's links collide with the other leg's (left contype 3 meets right conaffinity 2), not with
         their own, nor with the waist; all of them with the floor. Feet collide with either leg too, so
         crossing steps are physical. -->
    <default class="right_leg">
      <geom conaffinity="2"/>
    </default>
    <default class="left_leg">
      <geom contype="3"/>
    </default>
    <default class="foot">
      <geom conaffinity="1" material="foot"/>
    </default>
  </default>

  <asset>
    <material name="link" rgba="0.75 0.76 0.80 1"/>
    <material name="joint" rgba="0.20 0.22 0.27 1"/>
    <material name="torso" rgba="0.16 0.38 0.66 1"/>
    <material name="foot" rgba="0.22 0.22 0.24 1"/>
  </asset>

  <worldbody>
    <body name="waist" pos="0 0 1.065">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="3.2 0.3 0.3" xyaxes="0 1 0 -0.17 0 0.985"/>
      <geom name="pelvis" type="box" size="0.20 0.09 0.05" mass="6" material="torso"/>
      <geom name="torso" type="box" size="0.14 0.08 0.12" pos="0 0 0.20" mass="10" material="torso"/>

      <body name="right_hip_mount" pos="0.18 0 -0.04" childclass="right_leg">
        <geom name="right_hip_mount" type="cylinder" size="0.045 0.03" quat="0.7071068 0 0.7071068 0" mass="0.4" material="joint"/>
        <body name="right_hip_roll_link" pos="0 0 -0.03">
          <joint name="right_hip_roll" axis="0 -1 0" range="-0.35 0.35"/>
          <geom name="right_hip_roll_link" type="box" size="0.035 0.04 0.02" pos="0.024 0 -0.01" mass="0.8"/>
          <body name="right_hip_yaw_link" pos="0.0475 0 -0.025">
            <joint name="right_hip_yaw" axis="0 0 -1" range="-0.3 0.3"/>
            <geom name="right_hip_yaw_link" type="cylinder" size="0.04 0.015" mass="0.8" material="joint"/>
            <body name="right_thigh" pos="0 0 -0.03">
              <joint name="right_hip_pitch" axis="1 0 0" range="-0.6 1.0"/>
              <geom name="right_thigh" type="capsule" fromto="0 0 -0.03 0 0 -0.39" size="0.045" mass="2.8"/>
              <body name="right_knee_link" pos="0 0 -0.42">
                <joint name="right_knee" class="knee" axis="-1 0 0" range="-0.05 1.4"/>
                <geom name="right_knee_link" type="capsule" fromto="0 0 0 0 0 -0.06" size="0.04" mass="0.6" material="joint"/>
                <body name="right_shank" pos="0 0 -0.06">
                  <joint name="right_knee_passive" class="knee" axis="-1 0 0" range="-0.3 0.3" stiffness="300" springref="0" damping="1"/>
                  <geom name="right_shank" type="capsule" fromto="0 0 -0.03 0 0 -0.37" size="0.038" mass="2.2"/>
                  <body name="right_ankle_roll_link" pos="0 0 -0.40">
                    <joint name="right_ankle_roll" class="ankle" axis="0 -1 0"/>
                    <geom name="right_ankle_roll_link" type="cylinder" size="0.022 0.025" quat="0.7071068 0 0.7071068 0" mass="0.25" material="joint"/>
                    <body name="right_foot">
                      <joint name="right_ankle_pitch" class="ankle" axis="1 0 0"/>
                      <geom name="right_foot" class="foot" type="box" size="0.04 0.085 0.02" pos="0 0.015 -0.04" mass="0.7"/>
                      <site name="right_sole" pos="0 0.015 -0.06" size="0.01"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="left_hip_mount" pos="-0.18 0 -0.04" childclass="left_leg">
        <geom name="left_hip_mount" type="cylinder" size="0.045 0.03" quat="0.7071068 0 0.7071068 0" mass="0.4" material="joint"/>
        <body name="left_hip_roll_link" pos="0 0 -0.03">
          <joint name="left_hip_roll" axis="0 1 0" range="-0.35 0.35"/>
          <geom name="left_hip_roll_link" type="box" size="0.035 0.04 0.02" pos="-0.024 0 -0.01" mass="0.8"/>
          <body name="left_hip_yaw_link" pos="-0.0475 0 -0.025">
            <joint name="left_hip_yaw" axis="0 0 1" range="-0.3 0.3"/>
            <geom name="left_hip_yaw_link" type="cylinder" size="0.04 0.015" mass="0.8" material="joint"/>
            <body name="left_thigh" pos="0 0 -0.03">
              <joint name="left_hip_pitch" axis="1 0 0" range="-0.6 1.0"/>
              <geom name="left_thigh" type="capsule" fromto="0 0 -0.03 0 0 -0.39" size="0.045" mass="2.8"/>
              <body name="left_knee_link" pos="0 0 -0.42">
                <joint name="left_knee" class="knee" axis="-1 0 0" range="-0.05 1.4"/>
                <geom name="left_knee_link" type="capsule" fromto="0 0 0 0 0 -0.06" size="0.04" mass="0.6" material="joint"/>
                <body name="left_shank" pos="0 0 -0.06">
                  <joint name="left_knee_passive" class="knee" axis="-1 0 0" range="-0.3 0.3" stiffness="300" springref="0" damping="1"/>
                  <geom name="left_shank" type="capsule" fromto="0 0 -0.03 0 0 -0.37" size="0.038" mass="2.2"/>
                  <body name="left_ankle_roll_link" pos="0 0 -0.40">
                    <joint name="left_ankle_roll" class="ankle" axis="0 1 0"/>
                    <geom name="left_ankle_roll_link" type="cylinder" size="0.022 0.025" quat="0.7071068 0 0.7071068 0" mass="0.25" material="joint"/>
                    <body name="left_foot">
                      <joint name="left_ankle_pitch" class="ankle" axis="1 0 0"/>
                      <geom name="left_foot" class="foot" type="box" size="0.04 0.085 0.02" pos="0 0.015 -0.04" mass="0.7"/>
                      <site name="left_sole" pos="0 0.015 -0.06" size="0.01"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- A foot touches its own shank only through the ankle, which the shank already models. -->
    <exclude body1="right_shank" body2="right_foot"/>
    <exclude body1="left_shank" body2="left_foot"/>
  </contact>

  <keyframe>
    <!-- Standing on flat feet, soles within a micrometre of the floor, knees slightly bent, CoM
         0.86 m above the middle of the soles. -->
    <key name="home" qpos="0 -0.000227 1.049360 1 0 0 0
                           0 0 0.197975 0.378034 0 0 0.180059
                           0 0 0.197975 0.378034 0 0 0.180059"/>
  </keyframe>

  <!-- Table II: peak torques in N m, in Table II's joint order, right leg first. -->
  <actuator>
    <motor name="right_hip_roll" joint="right_hip_roll" gear="40"/>
    <motor name="right_hip_yaw" joint="right_hip_yaw" gear="25"/>
    <motor name="right_hip_pitch" joint="right_hip_pitch" gear="25"/>
    <motor name="right_knee" joint="right_knee" gear="25"/>
    <motor name="right_knee_passive" joint="right_knee_passive" gear="25"/>
    <motor name="right_ankle_roll" joint="right_ankle_roll" gear="15"/>
    <motor name="right_ankle_pitch" joint="right_ankle_pitch" gear="15"/>
    <motor name="left_hip_roll" joint="left_hip_roll" gear="40"/>
    <motor name="left_hip_yaw" joint="left_hip_yaw" gear="25"/>
    <motor name="left_hip_pitch" joint="left_hip_pitch" gear="25"/>
    <motor name="left_knee" joint="left_knee" gear="25"/>
    <motor name="left_knee_passive" joint="left_knee_passive" gear="25"/>
    <motor name="left_ankle_roll" joint="left_ankle_roll" gear="15"/>
    <motor name="left_ankle_pitch" joint="left_ankle_pitch" gear="15"/>
  </actuator>
</mujoco>
