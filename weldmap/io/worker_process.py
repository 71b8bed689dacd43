"""A worker process of this interpreter that runs the functions sent to it, one after the other.

Work that keeps one core busy while the other waits (the bead finder beside the simulated scan,
the error budget's variants beside the recording) goes to such a worker: ``python -m
weldmap.io.worker_process``, taking (function, arguments) pickled on its stdin and giving the
results, or the exceptions raised, pickled on its stdout. multiprocessing would fork this
process (its OpenGL context and thread pools) or, spawned, run the caller's main script again,
which a script without a ``__main__`` guard does not survive.

The functions must be importable by name (module-level), their arguments and results picklable.
What a function prints goes to the worker's stderr, the caller's terminal.
"""

from __future__ import annotations

import os
import pickle
import queue
import subprocess
import sys
import threading
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from typing import BinaryIO


class WorkerProcessError(RuntimeError):
    """The worker process ended, or could not be reached, before it answered."""


class WorkerProcess:
    """One worker process; :meth:`submit` gives a future of the function's result. The calls run
    in the order submitted. Use it as a context manager: leaving waits for what was submitted."""

    def __init__(self):
        self._process = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE)
        self._waiting: deque[Future] = deque()
        self._lock = threading.Lock()
        self._ended: str | None = None
        self._closing = False
        # the requests are written by a thread of their own: a pipe holds 64 kB, so a large request
        # (a batch of the scan's profiles, 8 MB) would hold the caller until the worker, busy with
        # the one before, read it all (a tenth of the ci scan's time, spent waiting)
        self._outbox: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
        self._writer = threading.Thread(target=self._write, daemon=True)
        self._writer.start()
        # the answers are read as they come: a pipe full both ways would stall the two processes
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def submit(self, fn: Callable, *args) -> Future:
        """fn(*args) in the worker, after everything submitted before it."""
        future: Future = Future()
        try:
            request = pickle.dumps((fn, args), protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError) as err:
            future.set_exception(WorkerProcessError(f"could not send {getattr(fn, '__name__', fn)} to the worker "
                                                    f"process: {type(err).__name__}: {err}"))
            return future
        with self._lock:
            if self._ended is not None or self._closing:
                why = f"has ended ({self._ended})" if self._ended is not None else "was closed"
                future.set_exception(WorkerProcessError(f"the worker process {why}: submit before close()"))
                return future
            self._waiting.append(future)
            self._outbox.put(request)
        return future

    def close(self) -> None:
        """Ends the worker once it has answered what it was sent."""
        with self._lock:
            if not self._closing:
                self._closing = True
                self._outbox.put(None)
        self._writer.join()
        self._reader.join()
        self._process.wait()

    def kill(self) -> None:
        """Ends the worker at once; what it had not answered fails with WorkerProcessError."""
        self._process.kill()
        self.close()

    def __enter__(self) -> WorkerProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _write(self) -> None:
        broken = False
        while (request := self._outbox.get()) is not None:
            if broken:
                continue
            try:
                self._process.stdin.write(request)
                self._process.stdin.flush()
            except OSError:
                broken = True  # the worker has ended: the reader fails what waits for an answer
        try:
            self._process.stdin.close()
        except OSError:
            pass

    def _read(self) -> None:
        why = "it closed its output"
        try:
            while True:
                ok, value = pickle.load(self._process.stdout)
                future = self._waiting.popleft()
                future.set_result(value) if ok else future.set_exception(value)
        except EOFError:
            pass
        except Exception as err:  # an answer that does not unpickle ends the exchange
            why = f"{type(err).__name__}: {err}"
        status = self._process.wait()
        with self._lock:
            self._ended = f"{why}, exit status {status}"
            while self._waiting:
                self._waiting.popleft().set_exception(
                    WorkerProcessError(f"the worker process ended before it answered ({self._ended})"))


def serve(requests: BinaryIO, answers: BinaryIO) -> None:
    """The worker's loop: every (function, arguments) read from requests, its result or exception
    written to answers."""
    while True:
        try:
            fn, args = pickle.load(requests)
        except EOFError:
            return
        try:
            answer = (True, fn(*args))
        except Exception as err:
            answer = (False, err)
        try:
            data = pickle.dumps(answer, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as err:  # a result or exception that does not pickle
            data = pickle.dumps((False, WorkerProcessError(f"{fn.__name__}'s answer does not pickle: "
                                                           f"{type(err).__name__}: {err}")))
        answers.write(data)
        answers.flush()


if __name__ == "__main__":
    # the answers get the stdout the caller reads; what the functions print goes to stderr
    answers = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    serve(sys.stdin.buffer, answers)
