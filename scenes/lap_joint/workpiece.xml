<mujoco model="lap_joint">
  <compiler angle="radian" meshdir="assets" texturedir="assets"/>

  <asset>
    <texture type="2d" colorspace="linear" name="plate_base_top" file="plate_base_top.png"/>
    <texture type="2d" colorspace="linear" name="plate_base_bottom" file="plate_base_bottom.png"/>
    <texture type="2d" colorspace="linear" name="plate_base_ymin" file="plate_base_ymin.png"/>
    <texture type="2d" colorspace="linear" name="plate_base_ymax" file="plate_base_ymax.png"/>
    <texture type="2d" colorspace="linear" name="plate_base_xmin" file="plate_base_xmin.png"/>
    <texture type="2d" colorspace="linear" name="plate_base_xmax" file="plate_base_xmax.png"/>
    <texture type="2d" colorspace="linear" name="plate_upper_top" file="plate_upper_top.png"/>
    <texture type="2d" colorspace="linear" name="plate_upper_bottom" file="plate_upper_bottom.png"/>
    <texture type="2d" colorspace="linear" name="plate_upper_ymin" file="plate_upper_ymin.png"/>
    <texture type="2d" colorspace="linear" name="plate_upper_ymax" file="plate_upper_ymax.png"/>
    <texture type="2d" colorspace="linear" name="plate_upper_xmin" file="plate_upper_xmin.png"/>
    <texture type="2d" colorspace="linear" name="plate_upper_xmax" file="plate_upper_xmax.png"/>
    <texture type="2d" colorspace="linear" name="weld_bead_0" file="weld_bead_0.png"/>
    <texture type="2d" colorspace="linear" name="marker_sheet_a" file="marker_sheet_a.png"/>
    <texture type="2d" colorspace="linear" name="marker_sheet_b" file="marker_sheet_b.png"/>
    <material name="plate_base_top" texture="plate_base_top" specular="0.7" shininess="0.45"/>
    <material name="plate_base_bottom" texture="plate_base_bottom" specular="0.7" shininess="0.45"/>
    <material name="plate_base_ymin" texture="plate_base_ymin" specular="0.7" shininess="0.45"/>
    <material name="plate_base_ymax" texture="plate_base_ymax" specular="0.7" shininess="0.45"/>
    <material name="plate_base_xmin" texture="plate_base_xmin" specular="0.7" shininess="0.45"/>
    <material name="plate_base_xmax" texture="plate_base_xmax" specular="0.7" shininess="0.45"/>
    <material name="plate_upper_top" texture="plate_upper_top" specular="0.7" shininess="0.45"/>
    <material name="plate_upper_bottom" texture="plate_upper_bottom" specular="0.7" shininess="0.45"/>
    <material name="plate_upper_ymin" texture="plate_upper_ymin" specular="0.7" shininess="0.45"/>
    <material name="plate_upper_ymax" texture="plate_upper_ymax" specular="0.7" shininess="0.45"/>
    <material name="plate_upper_xmin" texture="plate_upper_xmin" specular="0.7" shininess="0.45"/>
    <material name="plate_upper_xmax" texture="plate_upper_xmax" specular="0.7" shininess="0.45"/>
    <material name="weld_bead_0" texture="weld_bead_0" specular="1" shininess="0.8"/>
    <material name="marker_sheet_a" texture="marker_sheet_a" specular="0.1" shininess="0.1"/>
    <material name="marker_sheet_b" texture="marker_sheet_b" specular="0.1" shininess="0.1"/>
    <mesh name="plate_base_top" content_type="model/obj" file="plate_base_top.obj" inertia="shell"/>
    <mesh name="plate_base_bottom" content_type="model/obj" file="plate_base_bottom.obj" inertia="shell"/>
    <mesh name="plate_base_ymin" content_type="model/obj" file="plate_base_ymin.obj" inertia="shell"/>
    <mesh name="plate_base_ymax" content_type="model/obj" file="plate_base_ymax.obj" inertia="shell"/>
    <mesh name="plate_base_xmin" content_type="model/obj" file="plate_base_xmin.obj" inertia="shell"/>
    <mesh name="plate_base_xmax" content_type="model/obj" file="plate_base_xmax.obj" inertia="shell"/>
    <mesh name="plate_upper_top" content_type="model/obj" file="plate_upper_top.obj" inertia="shell"/>
    <mesh name="plate_upper_bottom" content_type="model/obj" file="plate_upper_bottom.obj" inertia="shell"/>
    <mesh name="plate_upper_ymin" content_type="model/obj" file="plate_upper_ymin.obj" inertia="shell"/>
    <mesh name="plate_upper_ymax" content_type="model/obj" file="plate_upper_ymax.obj" inertia="shell"/>
    <mesh name="plate_upper_xmin" content_type="model/obj" file="plate_upper_xmin.obj" inertia="shell"/>
    <mesh name="plate_upper_xmax" content_type="model/obj" file="plate_upper_xmax.obj" inertia="shell"/>
    <mesh name="weld_bead_0" content_type="model/obj" file="weld_bead_0.obj"/>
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
      <geom name="plate_upper_top" pos="0 -7.21645e-16 -1.12757e-16" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_upper_top" mesh="plate_upper_top"/>
      <geom name="plate_upper_bottom" pos="0 -7.21645e-16 -6.41848e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_upper_bottom" mesh="plate_upper_bottom"/>
      <geom name="plate_upper_ymin" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_upper_ymin" mesh="plate_upper_ymin"/>
      <geom name="plate_upper_ymax" pos="0 -8.04912e-16 -5.89806e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_upper_ymax" mesh="plate_upper_ymax"/>
      <geom name="plate_upper_xmin" pos="3.88578e-16 -2.35922e-16 -2.94903e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_upper_xmin" mesh="plate_upper_xmin"/>
      <geom name="plate_upper_xmax" pos="-3.88578e-16 -2.35922e-16 -2.94903e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="plate_upper_xmax" mesh="plate_upper_xmax"/>
      <geom name="plate_upper_collision" size="0.15 0.06 0.003" pos="0 0.09 0.011" type="box" group="3" rgba="0.5 0.5 0.5 0"/>
      <geom name="weld_bead_0" pos="1.25767e-17 -2.42861e-16 -9.19403e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="weld_bead_0" mesh="weld_bead_0"/>
      <geom name="marker_sheet_a" pos="0 1.63758e-15 -1.19262e-18" quat="1 0 0 0" type="mesh" material="marker_sheet_a" mesh="marker_sheet_a"/>
      <geom name="marker_sheet_b" pos="0 -2.22045e-15 -1.19262e-18" quat="1 0 0 0" type="mesh" material="marker_sheet_b" mesh="marker_sheet_b"/>
    </body>
  </worldbody>
</mujoco>
