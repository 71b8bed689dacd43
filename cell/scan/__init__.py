"""The laser scan along the seam: executed by the simulated robot, validated against the scene, exported as URScript."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "run": ["run_scan"],
    "execute": ["ScanExecutionOptions"],
    "validation": ["scan_report", "validate_scan"],
    "urscript": ["check_urscript", "program_for_scan_path", "scan_program"],
})
