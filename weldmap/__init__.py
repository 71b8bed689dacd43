"""weldmap: photos in, seam map and scan path out. Robot- and simulator-agnostic.

The stages, each a module at the top with one entry point (they read and write a run folder,
docs/formats.md):

- ``weldmap.reconstruct.reconstruct(capture_dir, run_dir, ReconstructOptions())``: poses,
  intrinsics, depth maps and clouds in the marker frame;
- ``weldmap.segment.segment(capture_dir, run_dir, SegmentOptions())``: weld masks;
- ``weldmap.localize.localize(run_dir, LocalizeOptions())``: ``seam.json``;
- ``weldmap.scanplan.plan_scan(seam_map, ScanPlanOptions())`` and ``write_scan_path``: the scan;
- ``weldmap.budget.error_budget`` and ``weldmap.evaluate``: figures against a simulation's truth.

Below them: ``io`` (the files), ``sfm`` (COLMAP, stereo, the marker frame), ``seg`` (the model),
``seam`` (centrelines, lifting, fusion, confidence, laser profiles), ``plan`` and ``eval``.
"""
