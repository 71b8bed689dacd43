"""Ordering views to keep the arm's travel short: nearest-neighbour tour improved by 2-opt."""

from __future__ import annotations

import numpy as np


def travel_time_matrix(q_start: np.ndarray, q_views: np.ndarray, velocity_limit: np.ndarray) -> np.ndarray:
    """(N+1, N+1) lower bounds on move time (s) between configurations; index 0 is the start.

    The slowest joint at full speed bounds a synchronized move from below, which ranks moves
    the way the time-optimal trajectories will without planning each pair.
    """
    q = np.vstack([q_start, q_views])
    return np.max(np.abs(q[:, None, :] - q[None, :, :]) / velocity_limit, axis=2)


def _path_cost(order: list[int], cost: np.ndarray) -> float:
    path = [0] + order
    return float(sum(cost[a, b] for a, b in zip(path[:-1], path[1:])))


def order_views(q_start: np.ndarray, q_views: np.ndarray, velocity_limit: np.ndarray,
                max_passes: int = 50) -> list[int]:
    """Visiting order (indices into q_views) of an open tour from q_start.

    Nearest neighbour builds the tour, then 2-opt reverses sub-paths while that shortens it.
    """
    n = len(q_views)
    if n == 0:
        return []
    cost = travel_time_matrix(q_start, q_views, velocity_limit)
    remaining = set(range(1, n + 1))
    path = [0]
    while remaining:
        nearest = min(remaining, key=lambda j: cost[path[-1], j])
        path.append(nearest)
        remaining.remove(nearest)
    for _ in range(max_passes):
        improved = False
        for i in range(1, n):
            for k in range(i + 1, n + 1):
                a, b = path[i - 1], path[i]
                c = path[k]
                d = path[k + 1] if k + 1 <= n else None
                before = cost[a, b] + (cost[c, d] if d is not None else 0.0)
                after = cost[a, c] + (cost[b, d] if d is not None else 0.0)
                if after < before - 1e-12:
                    path[i:k + 1] = path[i:k + 1][::-1]
                    improved = True
        if not improved:
            break
    return [j - 1 for j in path[1:]]


def tour_cost(q_start: np.ndarray, q_views: np.ndarray, velocity_limit: np.ndarray, order: list[int]) -> float:
    """Sum of the lower-bound move times (s) along the order."""
    cost = travel_time_matrix(q_start, q_views, velocity_limit)
    return _path_cost([j + 1 for j in order], cost)
