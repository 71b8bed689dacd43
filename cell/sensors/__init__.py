"""The sensors' models: the camera's intrinsics and noise, the hand-eye calibration, the laser line
scanner and its line of sight."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "camera_model": ["CAMERA_PRESETS", "CameraModel", "apply_camera"],
    "scanner": ["ScannerSpec", "scan_profile"],
    "line_sight": ["LineSight"],
    "hand_eye": ["HandEyeError"],
})
