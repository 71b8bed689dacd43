"""One episode from capture to scan: its configuration tree, the run, the metrics, the report and its plots."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "config": ["EpisodeConfig", "STAGES", "stored_config"],
    "run": ["run_episode"],
    "metrics": ["flatten_metrics", "stage_times"],
    "report": ["write_report"],
})
