"""Evaluation against the ground truth: seam errors, mask scores, edge figures."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "seam_eval": ["evaluate_seam", "evaluate_seam_files", "plot_error_along_seam"],
    "mask_scores": ["MaskScores"],
})
