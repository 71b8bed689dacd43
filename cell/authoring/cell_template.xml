<mujoco model="weld_cell">
  <!-- The cell every generated scene starts from: a welding table with the part and its AprilTag
       sheets (workpiece.xml), a UR5e hanging from an overhead frame above the part. `cell scene new`
       writes the robot's path and the scene's name into a copy; see the scene's README.md. -->
  <compiler angle="radian" meshdir="assets" texturedir="assets" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <custom>
    <!-- which folder under robots/ the cell carries, and the prefix its names get here -->
    <text name="cell/robot" data="ur5e"/>
  </custom>

  <statistic center="0 0 1.0" extent="1.6"/>
  <visual>
    <!-- room for the default 1920x1080 camera; znear/zfar are fractions of the extent -->
    <global offwidth="1920" offheight="1080" fovy="45"/>
    <quality shadowsize="4096" offsamples="4"/>
    <map znear="0.01" zfar="8"/>
    <headlight ambient="0.15 0.15 0.15" diffuse="0.25 0.25 0.25" specular="0.1 0.1 0.1"/>
  </visual>

  <asset>
    <model name="ur5e" file="../../robots/ur5e/ur5e.xml"/>
    <model name="workpiece" file="workpiece.xml"/>
    <texture name="floor" type="2d" builtin="flat" rgb1="0.35 0.36 0.38" width="8" height="8"/>
    <material name="floor" texture="floor" specular="0.05"/>
    <material name="table_top" texture="table_top" specular="0.35" shininess="0.3"/>
    <texture name="table_top" type="2d" file="table_top.png"/>
    <mesh name="table_top" file="table_top.obj"/>
    <material name="frame" rgba="0.85 0.55 0.10 1" specular="0.2"/>
    <material name="table_leg" rgba="0.20 0.20 0.22 1" specular="0.2"/>
  </asset>

  <default>
    <default class="static_visual">
      <geom contype="0" conaffinity="0" group="2"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.6 -0.8 2.6" dir="-0.3 0.4 -1" directional="true" castshadow="true"
           diffuse="0.75 0.74 0.72" specular="0.5 0.5 0.5"/>
    <light name="fill" pos="-1.0 0.8 2.4" dir="0.4 -0.3 -1" directional="true" castshadow="false"
           diffuse="0.30 0.31 0.34" specular="0.2 0.2 0.2"/>
    <geom name="floor" type="plane" size="3 3 0.1" material="floor"/>

    <!-- table top surface at z = 0.75 m; the workpiece frame lies on it -->
    <body name="table" pos="0 0 0.75">
      <geom name="table_top" type="mesh" mesh="table_top" material="table_top"/>
      <geom name="table_leg_0" type="box" size="0.03 0.03 0.36" pos="0.55 0.35 -0.39" material="table_leg"/>
      <geom name="table_leg_1" type="box" size="0.03 0.03 0.36" pos="-0.55 0.35 -0.39" material="table_leg"/>
      <geom name="table_leg_2" type="box" size="0.03 0.03 0.36" pos="0.55 -0.35 -0.39" material="table_leg"/>
      <geom name="table_leg_3" type="box" size="0.03 0.03 0.36" pos="-0.55 -0.35 -0.39" material="table_leg"/>
      <frame name="workpiece_mount">
        <attach model="workpiece" body="workpiece" prefix="workpiece/"/>
      </frame>
    </body>

    <!-- overhead frame: two posts beyond the table's short ends and a beam carrying the robot -->
    <body name="robot_frame" pos="0 0 0">
      <geom name="frame_post_0" type="box" size="0.04 0.04 0.8" pos="0.75 0 0.8" material="frame"/>
      <geom name="frame_post_1" type="box" size="0.04 0.04 0.8" pos="-0.75 0 0.8" material="frame"/>
      <geom name="frame_beam" type="box" size="0.79 0.05 0.04" pos="0 0 1.64" material="frame"/>
      <geom name="mount_plate" type="box" size="0.1 0.1 0.01" pos="0 0 1.59" material="frame"/>
      <!-- the base hangs from the plate: rotated half a turn about x, so its z points down -->
      <frame name="robot_mount" pos="0 0 1.58" quat="0 1 0 0">
        <attach model="ur5e" body="base" prefix="ur5e/"/>
      </frame>
    </body>
  </worldbody>

  <keyframe>
    <!-- hanging arm: upper arm down, forearm level, camera flange facing the table -->
    <key name="home" qpos="0 -1.5708 1.5708 1.5708 -1.5708 0" ctrl="0 -1.5708 1.5708 1.5708 -1.5708 0 0 0 0 0 0 0"/>
    <!-- folded up under the beam and off to +y: out of the way of cameras placed freely around the part -->
    <key name="park" qpos="1.5708 0 -2.8 0 1.5708 0" ctrl="1.5708 0 -2.8 0 1.5708 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
