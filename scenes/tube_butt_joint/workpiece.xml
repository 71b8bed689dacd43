<mujoco model="tube_butt_joint">
  <compiler angle="radian" meshdir="assets" texturedir="assets"/>

  <asset>
    <texture type="2d" colorspace="linear" name="tube_a_outer" file="tube_a_outer.png"/>
    <texture type="2d" colorspace="linear" name="tube_a_inner" file="tube_a_inner.png"/>
    <texture type="2d" colorspace="linear" name="tube_a_end0" file="tube_a_end0.png"/>
    <texture type="2d" colorspace="linear" name="tube_a_end1" file="tube_a_end1.png"/>
    <texture type="2d" colorspace="linear" name="tube_b_outer" file="tube_b_outer.png"/>
    <texture type="2d" colorspace="linear" name="tube_b_inner" file="tube_b_inner.png"/>
    <texture type="2d" colorspace="linear" name="tube_b_end0" file="tube_b_end0.png"/>
    <texture type="2d" colorspace="linear" name="tube_b_end1" file="tube_b_end1.png"/>
    <texture type="2d" colorspace="linear" name="weld_bead" file="weld_bead.png"/>
    <texture type="2d" colorspace="linear" name="marker_sheet_a" file="marker_sheet_a.png"/>
    <texture type="2d" colorspace="linear" name="marker_sheet_b" file="marker_sheet_b.png"/>
    <material name="tube_a_outer" texture="tube_a_outer" specular="0.7" shininess="0.45"/>
    <material name="tube_a_inner" texture="tube_a_inner" specular="0.7" shininess="0.45"/>
    <material name="tube_a_end0" texture="tube_a_end0" specular="0.7" shininess="0.45"/>
    <material name="tube_a_end1" texture="tube_a_end1" specular="0.7" shininess="0.45"/>
    <material name="tube_b_outer" texture="tube_b_outer" specular="0.7" shininess="0.45"/>
    <material name="tube_b_inner" texture="tube_b_inner" specular="0.7" shininess="0.45"/>
    <material name="tube_b_end0" texture="tube_b_end0" specular="0.7" shininess="0.45"/>
    <material name="tube_b_end1" texture="tube_b_end1" specular="0.7" shininess="0.45"/>
    <material name="weld_bead" texture="weld_bead" specular="1" shininess="0.8"/>
    <material name="marker_sheet_a" texture="marker_sheet_a" specular="0.1" shininess="0.1"/>
    <material name="marker_sheet_b" texture="marker_sheet_b" specular="0.1" shininess="0.1"/>
    <mesh name="tube_a_outer" content_type="model/obj" file="tube_a_outer.obj" inertia="shell"/>
    <mesh name="tube_a_inner" content_type="model/obj" file="tube_a_inner.obj" inertia="shell"/>
    <mesh name="tube_a_end0" content_type="model/obj" file="tube_a_end0.obj" inertia="shell"/>
    <mesh name="tube_a_end1" content_type="model/obj" file="tube_a_end1.obj" inertia="shell"/>
    <mesh name="tube_b_outer" content_type="model/obj" file="tube_b_outer.obj" inertia="shell"/>
    <mesh name="tube_b_inner" content_type="model/obj" file="tube_b_inner.obj" inertia="shell"/>
    <mesh name="tube_b_end0" content_type="model/obj" file="tube_b_end0.obj" inertia="shell"/>
    <mesh name="tube_b_end1" content_type="model/obj" file="tube_b_end1.obj" inertia="shell"/>
    <mesh name="weld_bead" content_type="model/obj" file="weld_bead.obj"/>
    <mesh name="marker_sheet_a" content_type="model/obj" file="marker_sheet_a.obj"/>
    <mesh name="marker_sheet_b" content_type="model/obj" file="marker_sheet_b.obj"/>
  </asset>

  <worldbody>
    <body name="workpiece">
      <geom name="tube_a_outer" pos="8.04912e-16 0 -2.18575e-16" quat="1 0 0 0" type="mesh" material="tube_a_outer" mesh="tube_a_outer"/>
      <geom name="tube_a_inner" pos="8.04912e-16 0 -2.18575e-16" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="tube_a_inner" mesh="tube_a_inner"/>
      <geom name="tube_a_end0" pos="5.27356e-16 0 -7.28584e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="tube_a_end0" mesh="tube_a_end0"/>
      <geom name="tube_a_end1" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="tube_a_end1" mesh="tube_a_end1"/>
      <geom name="tube_b_outer" pos="-8.04912e-16 0 -2.18575e-16" quat="1 0 0 0" type="mesh" material="tube_b_outer" mesh="tube_b_outer"/>
      <geom name="tube_b_inner" pos="-8.04912e-16 0 -2.18575e-16" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="tube_b_inner" mesh="tube_b_inner"/>
      <geom name="tube_b_end0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="tube_b_end0" mesh="tube_b_end0"/>
      <geom name="tube_b_end1" pos="-5.27356e-16 0 -7.28584e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="tube_b_end1" mesh="tube_b_end1"/>
      <geom name="weld_bead" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" material="weld_bead" mesh="weld_bead"/>
      <geom name="marker_sheet_a" pos="0 1.44329e-15 -1.19262e-18" quat="1 0 0 0" type="mesh" material="marker_sheet_a" mesh="marker_sheet_a"/>
      <geom name="marker_sheet_b" pos="0 -1.44329e-15 -1.19262e-18" quat="1 0 0 0" type="mesh" material="marker_sheet_b" mesh="marker_sheet_b"/>
    </body>
  </worldbody>
</mujoco>
