"""Seam localization: centrelines in the images, their lifting to 3D, fusion across views,
confidence, and the laser profiles."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "centerline": ["Centerline", "CenterlineOptions", "extract_centerlines"],
    "confidence": ["TrustOptions", "assess"],
    "fuse": ["FusionOptions"],
    "lift": ["LiftedPoints", "TriangulationOptions", "lift_by_triangulation", "lift_with_depth"],
    "hybrid": ["raise_to_surface"],
    "profiles": ["find_bead", "refine_seam"],
})
