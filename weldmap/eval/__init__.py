"""Evaluation against the ground truth: seam errors, mask scores, edge figures."""
