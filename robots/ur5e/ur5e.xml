<mujoco model="ur5e">
  <!-- Bodies sit in the standard-DH frames of the UR5e: body i is DH frame i-1, its joint turns
       about its local z, and the child offset is Tz(d_i) Tx(a_i) Rx(alpha_i). See README.md. -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="ur5e">
      <joint axis="0 0 1" armature="0.1" damping="0.5"/>
      <!-- a PD servo as two actuators: stiffness on the position target and damping on the
           velocity target, so a moving target is tracked without the lag of pure damping.
           Actuator defaults are shared by every actuator shortcut of a class, hence one class
           per kind of servo. -->
      <default class="size3">
        <joint range="-6.28319 6.28319"/>
        <position kp="10000" forcelimited="true" forcerange="-150 150" ctrlrange="-6.28319 6.28319"/>
        <default class="size3_elbow">
          <joint range="-3.14159 3.14159"/>
          <position ctrlrange="-3.14159 3.14159"/>
        </default>
      </default>
      <default class="size3_velocity">
        <velocity kv="400" forcelimited="true" forcerange="-150 150" ctrlrange="-3.14159 3.14159"/>
      </default>
      <default class="size1">
        <joint range="-6.28319 6.28319"/>
        <position kp="2000" forcelimited="true" forcerange="-28 28" ctrlrange="-6.28319 6.28319"/>
      </default>
      <default class="size1_velocity">
        <velocity kv="40" forcelimited="true" forcerange="-28 28" ctrlrange="-3.14159 3.14159"/>
      </default>
      <default class="visual">
        <geom type="cylinder" contype="0" conaffinity="0" group="2" density="0" material="ur_grey"/>
      </default>
      <default class="collision">
        <geom type="capsule" group="3" density="0" rgba="0.9 0.2 0.2 0.3"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="ur_grey" rgba="0.78 0.80 0.82 1" specular="0.4" shininess="0.5"/>
    <material name="ur_blue" rgba="0.45 0.62 0.80 1" specular="0.3" shininess="0.4"/>
    <material name="ur_black" rgba="0.12 0.12 0.13 1" specular="0.2"/>
  </asset>

  <worldbody>
    <body name="base" childclass="ur5e">
      <inertial pos="0 0 0.04" mass="4.0" diaginertia="0.0044 0.0044 0.0041"/>
      <geom class="visual" size="0.075 0.045" pos="0 0 0.045" material="ur_black"/>
      <geom class="collision" size="0.075 0.03" pos="0 0 0.06"/>

      <body name="shoulder_link" gravcomp="1">
        <inertial pos="0 0 0.12" mass="3.761" diaginertia="0.0103 0.0103 0.0067"/>
        <joint name="shoulder_pan_joint" class="size3"/>
        <geom class="visual" size="0.06 0.04" pos="0 0 0.11" material="ur_blue"/>
        <geom class="visual" size="0.06 0.07" pos="0 0 0.1625" quat="0.707107 0.707107 0 0"/>
        <geom class="collision" size="0.062 0.055" pos="0 0 0.1625" quat="0.707107 0.707107 0 0"/>

        <body name="upper_arm_link" pos="0 0 0.1625" quat="0.707107 0.707107 0 0" gravcomp="1">
          <inertial pos="-0.2125 0 0.138" mass="8.058" diaginertia="0.0151 0.1338 0.1338"/>
          <joint name="shoulder_lift_joint" class="size3"/>
          <geom class="visual" size="0.06 0.07" pos="0 0 0.07" material="ur_blue"/>
          <geom class="visual" size="0.046 0.2125" pos="-0.2125 0 0.138" quat="0.707107 0 0.707107 0"/>
          <geom class="visual" size="0.06 0.06" pos="-0.425 0 0.09" material="ur_blue"/>
          <geom class="collision" size="0.05 0.19" pos="-0.2125 0 0.138" quat="0.707107 0 0.707107 0"/>
          <geom class="collision" size="0.058 0.05" pos="-0.425 0 0.09"/>

          <body name="forearm_link" pos="-0.425 0 0" gravcomp="1">
            <inertial pos="-0.196 0 0.007" mass="2.846" diaginertia="0.0040 0.0400 0.0400"/>
            <joint name="elbow_joint" class="size3_elbow"/>
            <geom class="visual" size="0.038 0.196" pos="-0.1961 0 0.007" quat="0.707107 0 0.707107 0"/>
            <geom class="collision" size="0.04 0.17" pos="-0.1961 0 0.007" quat="0.707107 0 0.707107 0"/>

            <body name="wrist_1_link" pos="-0.3922 0 0" gravcomp="1">
              <inertial pos="0 0 0.12" mass="1.37" diaginertia="0.0022 0.0022 0.0015"/>
              <joint name="wrist_1_joint" class="size1"/>
              <geom class="visual" size="0.04 0.066" pos="0 0 0.0733" material="ur_blue"/>
              <geom class="collision" size="0.042 0.05" pos="0 0 0.08"/>

              <body name="wrist_2_link" pos="0 0 0.1333" quat="0.707107 0.707107 0 0" gravcomp="1">
                <inertial pos="0 0 0.06" mass="1.3" diaginertia="0.0020 0.0020 0.0014"/>
                <joint name="wrist_2_joint" class="size1"/>
                <geom class="visual" size="0.04 0.045" pos="0 0 0.06" material="ur_blue"/>
                <geom class="collision" size="0.042 0.03" pos="0 0 0.065"/>

                <body name="wrist_3_link" pos="0 0 0.0997" quat="0.707107 -0.707107 0 0" gravcomp="1">
                  <inertial pos="0 0 0.077" mass="0.365" diaginertia="0.0002 0.0002 0.0003"/>
                  <joint name="wrist_3_joint" class="size1"/>
                  <geom class="visual" size="0.04 0.035" pos="0 0 0.055" material="ur_blue"/>
                  <geom class="visual" size="0.032 0.005" pos="0 0 0.0946" material="ur_black"/>
                  <geom class="collision" size="0.042 0.02" pos="0 0 0.07"/>
                  <!-- Tool flange: ISO 9409-1-50-4-M6 face, z out of the flange. Tools attach here. -->
                  <site name="attachment_site" pos="0 0 0.0996" size="0.005" rgba="1 0 0 1" group="4"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- the base is welded to the world, so MuJoCo's parent-child filter does not cover it -->
    <exclude body1="base" body2="shoulder_link"/>
    <exclude body1="base" body2="upper_arm_link"/>
    <exclude body1="wrist_1_link" body2="wrist_3_link"/>
  </contact>

  <actuator>
    <position name="shoulder_pan" joint="shoulder_pan_joint" class="size3"/>
    <position name="shoulder_lift" joint="shoulder_lift_joint" class="size3"/>
    <position name="elbow" joint="elbow_joint" class="size3_elbow"/>
    <position name="wrist_1" joint="wrist_1_joint" class="size1"/>
    <position name="wrist_2" joint="wrist_2_joint" class="size1"/>
    <position name="wrist_3" joint="wrist_3_joint" class="size1"/>
    <velocity name="shoulder_pan_velocity" joint="shoulder_pan_joint" class="size3_velocity"/>
    <velocity name="shoulder_lift_velocity" joint="shoulder_lift_joint" class="size3_velocity"/>
    <velocity name="elbow_velocity" joint="elbow_joint" class="size3_velocity"/>
    <velocity name="wrist_1_velocity" joint="wrist_1_joint" class="size1_velocity"/>
    <velocity name="wrist_2_velocity" joint="wrist_2_joint" class="size1_velocity"/>
    <velocity name="wrist_3_velocity" joint="wrist_3_joint" class="size1_velocity"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="-1.5708 -1.5708 1.5708 -1.5708 -1.5708 0"
         ctrl="-1.5708 -1.5708 1.5708 -1.5708 -1.5708 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
