"""Sweeps: every cell of a grid is one episode, run as a Ray task, locally or on a cluster.

Ray tasks rather than Ray Tune trials: the grid is fixed in advance (no search algorithm, no
early stopping), every episode writes its own folder, and a task's retries on a lost worker
are what fault tolerance needs; Tune's trial bookkeeping would duplicate the run folders.

Each task supervises its episode in a child process, so a timeout kills exactly that
episode, and a crash inside it (a segfaulting library) is recorded instead of taking the
worker down. A worker lost mid-way (its process or node dies) is retried by Ray up to
``max_retries`` times. The driver writes ``sweep_status.json`` into every episode folder as
results arrive; ``results.parquet`` / ``results.csv`` are built from the folders, so a re-run
skips finished episodes and retries failed ones.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from cell.episode.config import EpisodeConfig, stored_config
from cell.errors import CellError
from cell.sweep.grid import SweepGrid, episode_id
from cell.sweep.results import STATUS_FILE, write_results

FAULTS = ("crash_worker", "raise", "hang")
"""Fault injection, for tests of the sweep itself: the task's worker process dies (Ray retries it,
then gives up), the episode raises, or it never finishes (the timeout ends it)."""


@dataclass(frozen=True)
class SweepOptions:
    address: str | None = None
    """Ray cluster to join ("auto", "host:port", "ray://host:port"); None starts a local instance."""
    workers: int | None = None
    """Episodes at once on a local instance (default: one per CPU core)."""
    max_retries: int = 2
    """Retries of a task whose worker was lost."""
    faults: dict[str, str] = field(default_factory=dict)
    """episode id: one of FAULTS."""
    episode: Callable[[EpisodeConfig, Path], dict] | None = None
    """What runs one cell (default ``cell.episode.run.run_episode``): a module-level function the workers
    can import, writing ``config.json`` and ``metrics.json`` into its run folder as run_episode does."""

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise CellError(f"workers must be at least 1 (episodes at once), got {self.workers}")
        if self.max_retries < 0:
            raise CellError(f"max_retries must be 0 or more, got {self.max_retries}")


CHILD_ERROR_FILE = ".episode_error.json"
"""Written into the run folder by a child whose episode raised: the error, whether or not the episode
got as far as writing metrics.json (a metrics.json from an earlier attempt must not stand in for it)."""


def _run_child(config: EpisodeConfig, run: str, fault: str | None,
               episode: Callable[[EpisodeConfig, Path], dict] | None) -> None:
    if episode is None:
        from cell.episode.run import run_episode as episode
    try:
        if fault == "raise":
            raise RuntimeError("injected fault")
        if fault == "hang":
            time.sleep(1e6)
        episode(config, Path(run))
    except Exception as err:
        Path(run).mkdir(parents=True, exist_ok=True)
        metrics_path = Path(run) / "metrics.json"
        stage = json.loads(metrics_path.read_text()).get("failed_stage") if metrics_path.is_file() and \
            metrics_path.stat().st_mtime >= _started_at else None
        (Path(run) / CHILD_ERROR_FILE).write_text(json.dumps({"stage": stage, "error": f"{type(err).__name__}: {err}"})
                                                  + "\n")
        raise


_started_at = time.time()  # in a child: when its process began


def run_supervised(config: EpisodeConfig, run: str, timeout_s: float, fault: str | None = None,
                   episode: Callable[[EpisodeConfig, Path], dict] | None = None) -> dict:
    """The episode in a child process with a time limit; returns its status record."""
    if fault == "crash_worker":
        os._exit(17)  # the Ray worker itself dies: a lost worker
    started = time.perf_counter()
    (Path(run) / CHILD_ERROR_FILE).unlink(missing_ok=True)
    child = multiprocessing.get_context("spawn").Process(target=_run_child, args=(config, run, fault, episode),
                                                         daemon=True)
    child.start()
    child.join(timeout_s)
    wall = time.perf_counter() - started
    if child.is_alive():
        child.kill()
        child.join()
        return {"status": "timeout", "error": f"no result within {timeout_s:.0f} s; the episode was stopped",
                "wall_s": wall}
    if child.exitcode != 0:
        error_path = Path(run) / CHILD_ERROR_FILE
        raised = json.loads(error_path.read_text()) if error_path.is_file() else {}
        error = raised.get("error") or f"the episode's process ended with exit code {child.exitcode}"
        stage = raised.get("stage")
        return {"status": "failed", "error": f"{stage}: {error}" if stage else error, "wall_s": wall}
    return {"status": "done", "error": "", "wall_s": wall}


def is_finished(run: Path, config: EpisodeConfig) -> bool:
    metrics, stored = run / "metrics.json", run / "config.json"
    if not (metrics.is_file() and stored.is_file()):
        return False
    try:
        same = stored_config(run) == config
    except CellError:  # not an episode this version can read: run it again
        return False
    return same and "failed_stage" not in json.loads(metrics.read_text())


def _check_address(address: str) -> None:
    if address == "auto":
        return
    host_port = address.split("://", 1)[-1].rsplit("/", 1)[0]
    host, _, port = host_port.rpartition(":")
    if not host or not port.isdigit():
        raise CellError(f"cluster address {address!r} is not host:port (or ray://host:port, or auto)")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as err:
        raise CellError(f"the Ray cluster at {address} does not answer ({err}); is `ray start --head` running "
                        "there, and the port open?") from err


def _start_ray(options: SweepOptions) -> None:
    import ray

    env = {"env_vars": {k: v for k, v in os.environ.items() if k in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}}
    if options.address is not None:
        _check_address(options.address)
        ray.init(address=options.address, runtime_env=env, log_to_driver=False)
    else:
        ray.init(num_cpus=options.workers or os.cpu_count(), include_dashboard=False, runtime_env=env,
                 log_to_driver=False)


@dataclass(frozen=True)
class EpisodeTask:
    """One episode for a Ray worker: its config, its run folder and what runs it."""

    config: EpisodeConfig
    run: Path
    episode: Callable[[EpisodeConfig, Path], dict] | None = None
    """A picklable callable (module-level function or frozen dataclass); None: ``run_episode``."""
    fault: str | None = None


def run_tasks(tasks: dict[str, EpisodeTask], timeout_s: float, options: SweepOptions,
              record: Callable[[str, dict], None], counts: dict,
              progress: Callable[[dict], None] | None = None) -> None:
    """Every task as a Ray task, each supervised with the time limit; ``record(name, status)``
    as each ends, ``counts`` (done, failed, running, queued) kept and reported as they change."""
    import ray

    report = progress or (lambda counts: None)
    if not tasks:
        report(dict(counts))
        return
    _start_ray(options)
    slots = max(int(ray.cluster_resources().get("CPU", 1)), 1)

    def update(n_pending: int) -> None:
        counts["running"] = min(n_pending, slots)
        counts["queued"] = n_pending - counts["running"]
        report(dict(counts))

    try:
        remote = ray.remote(num_cpus=1, max_retries=options.max_retries, retry_exceptions=False)(run_supervised)
        pending = {remote.remote(task.config, str(task.run), timeout_s, task.fault, task.episode): name
                   for name, task in tasks.items()}
        update(len(pending))
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=2.0)
            for ref in ready:
                name = pending.pop(ref)
                try:
                    status = ray.get(ref)
                except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError) as err:
                    status = {"status": "failed", "error": f"worker lost ({options.max_retries} retries): "
                              f"{type(err).__name__}", "wall_s": None}
                except ray.exceptions.RayTaskError as err:  # the supervisor itself raised
                    status = {"status": "failed", "error": f"the task raised {err.cause!r}", "wall_s": None}
                record(name, status)
                counts["done" if status["status"] == "done" else "failed"] += 1
                update(len(pending))
    finally:
        ray.shutdown()


def write_status(folder: Path, status: dict) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / STATUS_FILE).write_text(json.dumps(status, default=str) + "\n")


def run_sweep(grid: SweepGrid, out: Path, options: SweepOptions = SweepOptions(),
              progress: Callable[[dict], None] | None = None) -> list[dict]:
    """Run every unfinished episode of the grid; returns the results table's rows."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "grid.json").write_text(json.dumps({"preset": grid.preset, "timeout_s": grid.timeout_s,
                                               "error_budget": grid.error_budget, "scan_execution": grid.scan_execution,
                                               "axes": {k: list(v) for k, v in grid.axes}}, indent=1, default=str)
                                   + "\n")
    cells = {episode_id(cell): cell for cell in grid.cells()}
    unknown_faults = sorted(set(options.faults) - set(cells)) + sorted(set(options.faults.values()) - set(FAULTS))
    if unknown_faults:
        raise CellError(f"fault injection names no episode or fault of this grid: {', '.join(unknown_faults)}")
    tasks = {name: EpisodeTask(grid.episode_config(cell), out / "episodes" / name, options.episode,
                               options.faults.get(name))
             for name, cell in cells.items()}
    todo = {name: task for name, task in tasks.items() if not is_finished(task.run, task.config)}
    counts = {"total": len(cells), "skipped": len(cells) - len(todo), "done": 0, "failed": 0, "running": 0,
              "queued": len(todo)}
    run_tasks(todo, grid.timeout_s, options, lambda name, status: write_status(todo[name].run,
                                                                                {**status, "cell": cells[name]}),
              counts, progress)
    return write_results(out, cells)
