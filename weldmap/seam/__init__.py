"""Seam localization: centrelines in the images, their lifting to 3D, fusion across views, confidence, and the laser profiles."""
