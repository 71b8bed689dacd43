"""A worker process answers in the order it was asked, raises what the function raised, keeps
what the function prints out of its answers, and fails what it had not answered when it dies."""

from __future__ import annotations

import math
import time

import pytest

from weldmap.io.worker_process import WorkerProcess, WorkerProcessError


def test_the_answers_come_in_order_and_an_exception_is_raised_as_raised():
    with WorkerProcess() as worker:
        shown = worker.submit(print, "printed by the worker: on its stderr, not in its answers")
        factorials = [worker.submit(math.factorial, n) for n in range(8)]
        bad = worker.submit(int, "not a number")
        after = worker.submit(math.hypot, 3.0, 4.0)
        assert shown.result() is None
        assert [f.result() for f in factorials] == [math.factorial(n) for n in range(8)]
        with pytest.raises(ValueError, match="invalid literal"):
            bad.result()
        assert after.result() == 5.0  # the worker goes on after a failed call


def test_a_function_that_cannot_be_sent_fails_at_once_and_the_worker_goes_on():
    with WorkerProcess() as worker:
        with pytest.raises(WorkerProcessError, match="could not send"):
            worker.submit(lambda: 1).result()
        assert worker.submit(math.factorial, 3).result() == 6


def test_what_a_dead_worker_had_not_answered_fails_and_so_does_what_comes_after():
    worker = WorkerProcess()
    sleeping = worker.submit(time.sleep, 30)
    queued = worker.submit(math.factorial, 3)
    worker.kill()
    for future in (sleeping, queued, worker.submit(math.factorial, 4)):
        with pytest.raises(WorkerProcessError, match="ended"):
            future.result(timeout=10)
