"""The pipeline's files: captures, cameras, marker layouts, registered views, seam maps, ground truth, stage records and progress."""
