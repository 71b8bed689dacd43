"""The sensors' models: the camera's intrinsics and noise, the hand-eye calibration, the laser line scanner and its line of sight."""
