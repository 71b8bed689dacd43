"""The beads of a scan's profiles, found in a worker process while the simulation goes on.

The simulated scan keeps one core busy (MuJoCo's steps, the profiles' ray casts, the clearance
checks), and the refined seam's bead finder takes each profile on its own, so the profiles go to
a worker process (:class:`~weldmap.io.worker_process.WorkerProcess`) in batches as the
simulation makes them: the refined seam then waits only for the last batch, not for all of them
one after the other (2.7 s of the ci scan's 9.4 s). The bead finder takes about as long a profile
as the simulation takes to make one, so where the worker falls behind the profiles wait, and
those left when the scan ends are found in the scan's process while the worker finishes.
"""

from __future__ import annotations

import warnings
from concurrent.futures import Future

import numpy as np

from weldmap.io.worker_process import WorkerProcess, WorkerProcessError
from weldmap.seam.profiles import BeadInProfile, find_beads

BATCH_PROFILES = 256
"""Profiles a batch holds: a few tenths of a second of the worker's time, so that the last batch,
which the refined seam waits for, is short, and the batches (30 kB a profile) are few."""


MAX_BATCHES_HELD = 2
"""Batches the worker holds at most: where it falls behind (on the ci scan the bead finder takes
about as long a profile as the simulation does), the profiles wait here, and what is left when
the scan ends is shared between the worker and this process, which is free then."""


class SideBeadFinder:
    """Finds :func:`~weldmap.seam.profiles.find_bead` of every profile :meth:`add`-ed, in a worker
    process; :meth:`beads` gives them in the order they came. Should the worker fail, the beads
    are found here instead, with a warning: the scan's profiles are never lost to it."""

    def __init__(self, batch_profiles: int = BATCH_PROFILES):
        if batch_profiles < 1:
            raise ValueError(f"batch_profiles {batch_profiles}: a batch holds one profile or more")
        self.batch_profiles = batch_profiles
        self._profiles: list[np.ndarray] = []
        self._n_sent = 0
        self._found: list[Future] = []
        self._worker = WorkerProcess()

    def add(self, points_scanner_m: np.ndarray) -> None:
        """One profile's points ((P, 3) in the scanner's frame, NaN rows where it saw nothing)."""
        self._profiles.append(np.asarray(points_scanner_m))
        if len(self._profiles) - self._n_sent >= self.batch_profiles and \
                sum(not found.done() for found in self._found) < MAX_BATCHES_HELD:
            self._send()

    def beads(self) -> list[BeadInProfile | None]:
        """Every added profile's bead (None where it has none), in order: those not sent yet found
        here while the worker finishes what it holds."""
        rest = find_beads(self._profiles[self._n_sent:])
        try:
            sent = [bead for found in self._found for bead in found.result()]
        except WorkerProcessError as err:
            warnings.warn(f"finding the scan's beads in a worker process failed ({err}); finding them here",
                          stacklevel=2)
            sent = find_beads(self._profiles[:self._n_sent])
        return sent + rest

    def close(self) -> None:
        self._worker.close()

    def __enter__(self) -> SideBeadFinder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _send(self) -> None:
        if self._n_sent < len(self._profiles):
            self._found.append(self._worker.submit(find_beads, self._profiles[self._n_sent:]))
            self._n_sent = len(self._profiles)
