<mujoco model="t_joint">
  <compiler angle="radian" meshdir="assets" texturedir="assets"/>

  <asset>
    <texture type="2d" colorspace="linear" name="plate_base_top" file="plate_base_top.png"/>
    <texture type="2d" colorspace="linear" name="plate_base_bottom" file="plate_base_bottom.png"/>
    <texture type="2d" colorspace="linear" name="plate_base_ymin" file="plate_base_ymin.png"/>
    <texture type="2d" colorspace="linear" name="plate_base_ymax" file="plate_base_ymax.png"/>
    <texture type="2d" colorspace="linear" name="plate_base_xmin" file="plate_base_xmin.png"/>
    <texture type="2d" colorspace="linear" name="plate_base_xmax" file="plate_base_xmax.png"/>
    <texture type="2d" colorspace="linear" name="plate_web_top" file="plate_web_top.png"/>
    <texture type="2d" colorspace="linear" name="plate_web_bottom" file="plate_web_bottom.png"/>
    <texture type="2d" colorspace="linear" name="plate_web_ymin" file="plate_web_ymin.png"/>
    <texture type="2d" colorspace="linear" name="plate_web_ymax" file="plate_web_ymax.png"/>
    <texture type="2d" colorspace="linear" name="plate_web_xmin" file="plate_web_xmin.png"/>
    <texture type="2d" colorspace="linear" name="plate_web_xmax" file="plate_web_xmax.png"/>
    <texture type="2d" colorspace="linear" name="weld_bead_0" file="weld_bead_0.png"/>
    <texture type="2d" colorspace="linear" name="weld_bead_1" file="weld_bead_1.png"/>
    <texture type="2d" colorspace="linear" name="marker_sheet_a" file="marker_sheet_a.png"/>
    <texture type="2d" colorspace="linear" name="marker_sheet_b" file="marker_sheet_b.png"/>
    <material name="plate_base_top" texture="plate_base_top" specular="0.7" shininess="0.45"/>
    <material name="plate_base_bottom" texture="plate_base_bottom" specular="0.7" shininess="0.45"/>
    <material name="plate_base_ymin" texture="plate_base_ymin" specular="0.7" shininess="0.45"/>
    <material name="plate_base_ymax" texture="plate_base_ymax" specular="0.7" shininess="0.45"/>
    <material name="plate_base_xmin" texture="plate_base_xmin" specular="0.7" shininess="0.45"/>
    <material name="plate_base_xmax" texture="plate_base_xmax" specular="0.7" shininess="0.45"/>
    <material name="plate_web_top" texture="plate_web_top" specular="0.7" shininess="0.45"/>
    <material name="plate_web_bottom" texture="plate_web_bottom" specular="0.7" shininess="0.45"/>
    <material name="plate_web_ymin" texture="plate_web_ymin" specular="0.7" shininess="0.45"/>
    <material name="plate_web_ymax" texture="plate_web_ymax" specular="0.7" shininess="0.45"/>
    <material name="plate_web_xmin" texture="plate_web_xmin" specular="0.7" shininess="0.45"/>
    <material name="plate_web_xmax" texture="plate_web_xmax" specular="0.7" shininess="0.45"/>
    <material name="weld_bead_0" texture="weld_bead_0" specular="1" shininess="0.8"/>
    <material name="weld_bead_1" texture="weld_bead_1" specular="1" shininess="0.8"/>
    <material name="marker_sheet_a" texture="marker_sheet_a" specular="0.1" shininess="0.1"/>
    <material name="marker_sheet_b" texture="marker_sheet_b" specular="0.1" shininess="0.1"/>
    <mesh name="plate_base_top" content_type="model/obj" file="plate_base_top.obj" inertia="shell"/>
    <mesh name="plate_base_bottom" content_type="model/obj" file="plate_base_bottom.obj" inertia="shell"/>
    <mesh name="plate_base_ymin" content_type="model/obj" file="plate_base_ymin.obj" inertia="shell"/>
    <mesh name="plate_base_ymax" content_type="model/obj" file="plate_base_ymax.obj" inertia="shell"/>
    <mesh name="plate_base_xmin" content_type="model/obj" file="plate_base_xmin.obj" inertia="shell"/>
    <mesh name="plate_base_xmax" content_type="model/obj" file="plate_base_xmax.obj" inertia="shell"/>
    <mesh name="plate_web_top" content_type="model/obj" file="plate_web_top.obj" inertia="shell"/>
    <mesh name="plate_web_bottom" content_type="model/obj" file="plate_web_bottom.obj" inertia="shell"/>
    <mesh name="plate_web_ymin" content_type="model/obj" file="plate_web_ymin.obj" inertia="shell"/>
    <mesh name="plate_web_ymax" content_type="model/obj" file="plate_web_ymax.obj" inertia="shell"/>
    <mesh name="plate_web_xmin" content_type="model/obj" file="plate_web_xmin.obj" inertia="shell"/>
    <mesh name="plate_web_xmax" content_type="model/obj" file="plate_web_xmax.obj" inertia="shell"/>
    <mesh name="weld_bead_0" content_type="model/obj" file="weld_bead_0.obj"/>
    <mesh name="weld_bead_1" content_type="model/obj" file="weld_bead_1.obj"/>
    <mesh name="marker_sheet_a" content_type="model/obj" file="marker_sheet_a.obj"/>
    <mesh name="marker_sheet_b" content_type="model/obj" file="marker_sheet_b.obj"/>
  </asset>

  <worldbody>
    <body name="workpiece">
      <geom name="plate_base_top" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_base_top" mesh="plate_base_top"/>
      <geom name="plate_base_bottom" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_base_bottom" mesh="plate_base_bottom"/>
      <geom name="plate_base_ymin" pos="0 4.30211e-16 -2.1684e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_base_ymin" mesh="plate_base_ymin"/>
      <geom name="plate_base_ymax" pos="0 -4.30211e-16 -2.1684e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_base_ymax" mesh="plate_base_ymax"/>
      <geom name="plate_base_xmin" pos="3.88578e-16 0 -1.04083e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_base_xmin" mesh="plate_base_xmin"/>
      <geom name="plate_base_xmax" pos="-3.88578e-16 0 -1.04083e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_base_xmax" mesh="plate_base_xmax"/>
      <geom name="plate_base_collision" size="0.15 0.08 0.004" pos="0 0 0.004" type="box" group="3" rgba="0.5 0.5 0.5 0"/>
      <geom name="plate_web_top" pos="0 0 -6.245e-16" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_web_top" mesh="plate_web_top"/>
      <geom name="plate_web_bottom" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_web_bottom" mesh="plate_web_bottom"/>
      <geom name="plate_web_ymin" pos="0 2.1684e-17 -2.28983e-16" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_web_ymin" mesh="plate_web_ymin"/>
      <geom name="plate_web_ymax" pos="0 -2.1684e-17 -2.28983e-16" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_web_ymax" mesh="plate_web_ymax"/>
      <geom name="plate_web_xmin" type="mesh" contype="0" conaffinity="0" material="plate_web_xmin" mesh="plate_web_xmin"/>
      <geom name="plate_web_xmax" type="mesh" contype="0" conaffinity="0" material="plate_web_xmax" mesh="plate_web_xmax"/>
      <geom name="plate_web_collision" size="0.15 0.004 0.035" pos="0 0 0.043" type="box" group="3" rgba="0.5 0.5 0.5 0"/>
      <geom name="weld_bead_0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="weld_bead_0" mesh="weld_bead_0"/>
      <geom name="weld_bead_1" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="weld_bead_1" mesh="weld_bead_1"/>
      <geom name="marker_sheet_a" pos="0 1.63758e-15 -1.19262e-18" quat="1 0 0 0" type="mesh" material="marker_sheet_a" mesh="marker_sheet_a"/>
      <geom name="marker_sheet_b" pos="0 -1.63758e-15 -1.19262e-18" quat="1 0 0 0" type="mesh" material="marker_sheet_b" mesh="marker_sheet_b"/>
    </body>
  </worldbody>
</mujoco>
