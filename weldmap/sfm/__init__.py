"""Structure from motion: COLMAP, dense stereo, the AprilTag metric frame, tag detection and triangulation."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "colmap": ["extract_sift"],
    "dense": ["DenseOptions", "stereo_depth"],
    "metric_frame": ["fit_marker_frame"],
    "tags": ["TagDetections", "detect_tags"],
    "triangulate": ["triangulate_many"],
})
