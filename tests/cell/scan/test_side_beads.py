"""The scan's beads found in a worker process are the ones found here, in order; a worker that
falls behind holds MAX_BATCHES_HELD batches and the rest are found here; a worker that dies
leaves them found here, with a warning."""

from __future__ import annotations

import time

import numpy as np
import pytest

from cell.scan.side_beads import MAX_BATCHES_HELD, SideBeadFinder
from weldmap.seam.profiles import find_beads

from ...weldmap.seam.test_profiles import _butt, _profile


def _profiles() -> list[np.ndarray]:
    # beads at different offsets, and flat steel and an empty profile without any
    profiles = [_profile(_butt(centre_m=0.0003 * k), seed=k) for k in range(5)]
    profiles.insert(2, _profile(lambda x: 0.001 * x, seed=9))
    profiles.append(np.full((1280, 3), np.nan))
    return profiles


def _same(found, expected) -> bool:
    return len(found) == len(expected) and all(
        (a is None and b is None) or (a is not None and b is not None and np.array_equal(a.crown_scanner_m,
                                                                                        b.crown_scanner_m))
        for a, b in zip(found, expected))


def test_the_worker_gives_every_profiles_bead_in_order():
    profiles = _profiles()
    with SideBeadFinder(batch_profiles=3) as side:  # two whole batches and a part of one
        for points in profiles:
            side.add(points)
        found = side.beads()
    expected = find_beads(profiles)
    assert sum(b is None for b in expected) == 2
    assert _same(found, expected)


def test_a_busy_worker_holds_a_few_batches_and_the_rest_are_found_here():
    profiles = _profiles()
    with SideBeadFinder(batch_profiles=1) as side:
        side._worker.submit(time.sleep, 0.5)  # busy until every profile has come
        for points in profiles:
            side.add(points)
        assert side._n_sent == MAX_BATCHES_HELD < len(profiles)
        found = side.beads()
    assert _same(found, find_beads(profiles))


def test_a_worker_that_dies_leaves_the_beads_found_here():
    profiles = _profiles()
    with SideBeadFinder(batch_profiles=2) as side:
        side.add(profiles[0])
        side._worker.kill()
        for points in profiles[1:]:
            side.add(points)
        with pytest.warns(UserWarning, match="finding the scan's beads in a worker process failed"):
            found = side.beads()
    assert _same(found, find_beads(profiles))
