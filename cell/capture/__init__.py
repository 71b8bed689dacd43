"""Photographing the part: the capture's configuration, the views, the session that moves the arm
and renders, the joint log, previews and training datasets."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "config": ["CAPTURE_PRESETS", "CaptureConfig", "StrategyConfig"],
    "session": ["CaptureSession", "ViewRecord", "capture"],
    "viewpoints": ["Hemisphere", "Orbit", "SeamAware", "SeamPrior"],
    "joint_log": ["JointStates", "read_joint_states", "write_joint_states"],
    "preview": ["render_preview"],
    "dataset": ["DatasetConfig", "generate_dataset"],
})
