"""Structure from motion: COLMAP, dense stereo, the AprilTag metric frame, tag detection and triangulation."""
