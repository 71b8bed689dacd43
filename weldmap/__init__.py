"""weldmap: photos in, seam map and scan path out. Robot- and simulator-agnostic.

The stages, each a function of the package (they read and write a run folder,
docs/formats.md)::

    from weldmap import reconstruct, segment, localize, plan_scan, write_scan_path, read_seam_json

    segment(capture_dir, run_dir, SegmentOptions())          # weld masks
    reconstruct(capture_dir, run_dir, ReconstructOptions(dense_region="welds"))  # poses, intrinsics and
                                                             # depth round the welds, in the marker frame
    localize(run_dir, LocalizeOptions())                     # run_dir/seam.json
    plan = plan_scan(read_seam_json(run_dir / "seam.json"), ScanPlanOptions())
    write_scan_path(plan, run_dir / "scan_path.json", run_dir / "scan_path.csv")

``error_budget``, ``evaluate_reconstruction`` and ``evaluate_segmentation`` give figures against
a simulation's truth. Each stage lives in a module of its own (``reconstruction``,
``segmentation``, ``localization``, ``scanplan``, ``budget``, ``evaluate``); below them ``io``
(the files), ``sfm`` (COLMAP, stereo, the marker frame), ``seg`` (the model), ``seam``
(centrelines, lifting, fusion, confidence, laser profiles), ``plan`` and ``eval``.

The names are imported on first use, so that ``import weldmap`` costs nothing until a stage runs
(torch and pycolmap load with the stage that needs them).
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "reconstruction": ["reconstruct", "ReconstructOptions"],
    "segmentation": ["segment"],
    "seg.options": ["SegmentOptions"],
    "localization": ["localize", "LocalizeOptions", "LocalizeResult"],
    "scanplan": ["plan_scan", "ScanPlan", "write_scan_path", "read_scan_path"],
    "plan.options": ["ScanPlanOptions"],
    "io.seam_map": ["SeamMap", "read_seam_json"],
    "budget": ["error_budget"],
    "evaluate": ["evaluate_reconstruction", "evaluate_segmentation"],
    "errors": ["WeldmapError", "InputFileError", "UntrustedSeamError"],
})
