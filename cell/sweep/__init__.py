"""Many episodes as Ray tasks: sweeps over a grid of acquisition settings, and the generalization
benchmark over random parts of the part families; their results tables and reports."""

from cell.sweep.benchmark import BenchmarkRequest, run_benchmark
from cell.sweep.benchmark_report import BenchmarkTargets, write_benchmark_report
from cell.sweep.grid import SweepGrid
from cell.sweep.report import write_sweep_report
from cell.sweep.results import read_results
from cell.sweep.run import SweepOptions, run_sweep

__all__ = ["BenchmarkRequest", "BenchmarkTargets", "SweepGrid", "SweepOptions", "read_results", "run_benchmark",
           "run_sweep", "write_benchmark_report", "write_sweep_report"]
