"""Many episodes as Ray tasks: sweeps over a grid of acquisition settings, and the generalization
benchmark over random parts of the part families; their results tables and reports."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "benchmark": ["BenchmarkRequest", "run_benchmark"],
    "benchmark_report": ["BenchmarkTargets", "write_benchmark_report"],
    "grid": ["SweepGrid"],
    "report": ["write_sweep_report"],
    "results": ["read_results"],
    "run": ["SweepOptions", "run_sweep"],
})
