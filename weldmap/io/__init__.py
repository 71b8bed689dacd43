"""The pipeline's files: captures, cameras, marker layouts, registered views, weld masks, seam
maps, ground truth, stage records and progress, and worker processes for work beside a stage's."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "capture": ["Capture", "read_capture"],
    "camera": ["PinholeCamera", "read_cameras_json", "write_cameras_json"],
    "ground_truth": ["SeamTruth", "read_seam_csv"],
    "markers": ["MarkerLayout", "Tag"],
    "masks": ["read_weld_probabilities", "weld_pixels"],
    "seam_map": ["SeamConfidence", "SeamMap", "SeamPolyline", "read_seam_json", "write_seam_json", "write_seam_ply"],
    "views": ["RegisteredImage", "read_views"],
    "progress": ["StageProgress"],
    "worker_process": ["WorkerProcess", "WorkerProcessError"],
})
