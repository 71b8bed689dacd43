"""Wall time of a 4-episode ci sweep on a local Ray instance with 1 worker against 2 workers.

Each run starts from an empty folder (nothing to resume). The ratio shows what running two
episodes at once buys on this machine; on 2 cores COLMAP and torch already use both, so the
gain comes from the stages that do not (rendering, Python-side lifting and fusion).

Run: ``MUJOCO_GL=egl python benchmarks/sweep_bench.py [--workdir DIR]``.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from cell.sweep.grid import SweepGrid
from cell.sweep.run import SweepOptions, run_sweep

GRID = {"preset": "ci", "scan_execution": "placed", "axes": {"n_views": [10], "noise_scale": [1.0, 2.0], "seed": [0, 1]}}


def timed_sweep(out: Path, workers: int) -> tuple[float, int]:
    shutil.rmtree(out, ignore_errors=True)
    started = time.perf_counter()
    rows = run_sweep(SweepGrid.from_dict(GRID), out, SweepOptions(workers=workers))
    return time.perf_counter() - started, sum(r["status"] == "done" for r in rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", type=Path, default=Path("recordings/sweep_bench"))
    args = parser.parse_args()
    one, done_one = timed_sweep(args.workdir / "workers_1", 1)
    two, done_two = timed_sweep(args.workdir / "workers_2", 2)
    print(f"{'workers':>8s} {'wall s':>8s} {'episodes done':>14s}")
    print(f"{1:8d} {one:8.1f} {done_one:14d}")
    print(f"{2:8d} {two:8.1f} {done_two:14d}")
    print(f"speed-up of 2 workers over 1: {one / two:.2f}x")


if __name__ == "__main__":
    main()
