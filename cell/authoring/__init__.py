"""Authoring tools that write scene folders: parts, tables, textures. Scenes are data once written."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "scene_new": ["SceneRequest", "generate_scene"],
    "scene_random": ["generate_random_scene"],
    "families": ["FAMILIES", "random_part"],
    "part_import": ["Placement", "load_part"],
    "bead": ["BeadSpec"],
    "plate_joint": ["PlateJointSpec"],
    "meshio": ["TexturedMesh"],
    "marker_print": ["write_marker_print"],
})
