"""The beads of a scan's profiles, found in a second process while the simulation goes on.

The simulated scan keeps one core busy (MuJoCo's steps, the profiles' ray casts, the clearance
checks), and the refined seam's bead finder takes each profile on its own, so the profiles go to
a worker process in batches as the simulation makes them: the refined seam then waits only for
the last batch, not for all of them one after the other (2.7 s of the ci scan's 9.4 s).

The worker is this module run by the same interpreter (``python -m cell.scan.side_beads``),
reading batches of profiles from its stdin and writing their beads to its stdout, both
pickled: a multiprocessing pool would fork this process (its OpenGL context and thread pools)
or, spawned, run the caller's main script again, which a script without a ``__main__`` guard
does not survive.
"""

from __future__ import annotations

import pickle
import subprocess
import sys
import threading
import warnings
from typing import BinaryIO

import numpy as np

from weldmap.seam.profiles import BeadInProfile, find_beads

BATCH_PROFILES = 256
"""Profiles a batch holds: a few tenths of a second of the worker's time, so that the last batch,
which the refined seam waits for, is short, and the batches (30 kB a profile) are few."""


class SideBeadFinder:
    """Finds :func:`~weldmap.seam.profiles.find_bead` of every profile :meth:`add`-ed, in a worker
    process; :meth:`beads` gives them in the order they came. Should the worker fail, the beads
    are found here instead, with a warning: the scan's profiles are never lost to it."""

    def __init__(self, batch_profiles: int = BATCH_PROFILES):
        if batch_profiles < 1:
            raise ValueError(f"batch_profiles {batch_profiles}: a batch holds one profile or more")
        self.batch_profiles = batch_profiles
        self._profiles: list[np.ndarray] = []
        self._n_sent = self._n_batches = 0
        self._found: list[list[BeadInProfile | None]] = []
        self._failure: str | None = None
        self._worker = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE)
        # read as the worker writes: a full pipe both ways would stall the two processes
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def add(self, points_scanner_m: np.ndarray) -> None:
        """One profile's points ((P, 3) in the scanner's frame, NaN rows where it saw nothing)."""
        self._profiles.append(np.asarray(points_scanner_m))
        if len(self._profiles) - self._n_sent >= self.batch_profiles:
            self._send()

    def beads(self) -> list[BeadInProfile | None]:
        """Every added profile's bead (None where it has none), in order; waits for the worker."""
        self._send()
        self.close()
        if self._failure is None and len(self._found) != self._n_batches:
            self._failure = f"it answered {len(self._found)} of {self._n_batches} batches"
        if self._failure is not None:
            warnings.warn(f"the side process finding the scan's beads failed ({self._failure}); finding them here",
                          stacklevel=2)
            return find_beads(self._profiles)
        return [bead for batch in self._found for bead in batch]

    def close(self) -> None:
        """Ends the worker once it has answered what it was sent."""
        if self._worker.stdin is not None and not self._worker.stdin.closed:
            try:
                self._worker.stdin.close()
            except OSError:
                pass
        self._reader.join()
        if self._worker.wait() != 0 and self._failure is None:
            self._failure = f"exit status {self._worker.returncode}"

    def _send(self) -> None:
        if self._failure is not None or self._n_sent == len(self._profiles):
            return
        try:
            pickle.dump(self._profiles[self._n_sent:], self._worker.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self._worker.stdin.flush()
        except OSError as err:
            self._failure = f"{type(err).__name__}: {err}"
            return
        self._n_sent, self._n_batches = len(self._profiles), self._n_batches + 1

    def _read(self) -> None:
        try:
            while True:
                self._found.append(pickle.load(self._worker.stdout))
        except EOFError:
            pass
        except Exception as err:  # a broken answer: the beads are found here instead
            self._failure = f"{type(err).__name__}: {err}"

    def __enter__(self) -> SideBeadFinder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def serve(requests: BinaryIO, answers: BinaryIO) -> None:
    """The worker: the beads of every batch of profiles read from requests, written to answers."""
    while True:
        try:
            batch = pickle.load(requests)
        except EOFError:
            return
        pickle.dump(find_beads(batch), answers, protocol=pickle.HIGHEST_PROTOCOL)
        answers.flush()


if __name__ == "__main__":
    serve(sys.stdin.buffer, sys.stdout.buffer)
