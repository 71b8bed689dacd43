"""Evaluation of a seam map against the true seam centreline (``gt/seam.csv``), in the marker frame.

The true seam is given in the workpiece frame, which is the frame the markers' layout defines,
so the estimate is compared as it stands: no alignment. Error is the distance from an
estimated point to the true curve (the densified polyline); completeness is the share of the
visible true seam (stretches touching the table excluded, and reported) within the tolerance of
the estimate; precision the share of estimated points within the tolerance of the truth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from weldmap.io.ground_truth import SeamTruth, read_seam_csv
from weldmap.io.seam_map import SeamMap

WRONG_SEAM_M = 0.005
"""A seam whose median distance to the true seam exceeds this is a wrong seam (another feature
found, not the weld found imprecisely)."""
DENSIFY_STEP_M = 5e-5  # truth sampled 10x finer than the tolerances that matter


def densify(points_m: np.ndarray, closed: bool, step_m: float = DENSIFY_STEP_M) -> np.ndarray:
    """Points every step_m along a polyline (its vertices included)."""
    pts = np.vstack([points_m, points_m[:1]]) if closed and len(points_m) > 2 else points_m
    if len(pts) < 2:
        return pts.copy()
    out = []
    for a, b in zip(pts[:-1], pts[1:]):
        n = max(int(np.ceil(np.linalg.norm(b - a) / step_m)), 1)
        out.append(a + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (b - a))
    out.append(pts[-1:])
    return np.concatenate(out)


def _truth_curves(truth: SeamTruth) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dense true points, their hidden flag and their arc length along their own seam."""
    points, hidden, arc = [], [], []
    for seam_id in np.unique(truth.seam_id):
        sel = truth.seam_id == seam_id
        pts = truth.points_m[sel]
        closed = bool(np.linalg.norm(pts[0] - pts[-1]) < 2 * np.median(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
        dense = densify(pts, closed=closed)
        # hidden flag of the nearest original vertex
        hidden.append(truth.hidden[sel][cKDTree(pts).query(dense)[1]])
        points.append(dense)
        arc.append(np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    return np.concatenate(points), np.concatenate(hidden), np.concatenate(arc)


def distance_to_truth_m(points_m: np.ndarray, truth: SeamTruth) -> np.ndarray:
    """Distance (N,) of every point to the true seam curves (closed where the truth closes)."""
    if not len(points_m):
        return np.zeros(0)
    return cKDTree(_truth_curves(truth)[0]).query(points_m)[0]


def rmse_to_truth_mm(points_m: np.ndarray, truth: SeamTruth) -> float | None:
    """RMS distance (mm) of points to the true seam curves; None for no points."""
    if not len(points_m):
        return None
    return float(np.sqrt(np.mean(distance_to_truth_m(points_m, truth) ** 2)) * 1000)


def seam_verdicts(seam_map: SeamMap, error_m: np.ndarray) -> dict:
    """Per seam of the map (``error_m``: every point's distance to the truth, in the map's order):
    its median error, whether it is wrong (median farther than WRONG_SEAM_M) and whether localize
    trusted it; and the counts metrics.json keeps."""
    rows, start = [], 0
    for seam in seam_map.seams:
        errors = error_m[start:start + len(seam.points_m)]
        start += len(seam.points_m)
        trusted = seam.confidence is None or seam.confidence.trusted
        rows.append({"length_mm": seam.length_m * 1000, "median_error_mm": float(np.median(errors) * 1000),
                     "wrong": bool(np.median(errors) > WRONG_SEAM_M), "trusted": trusted})
    return {"n_seams": len(rows), "untrusted_seams": sum(not r["trusted"] for r in rows),
            "wrong_seams": sum(r["wrong"] for r in rows),
            "confident_wrong_seams": sum(r["wrong"] and r["trusted"] for r in rows), "seams": rows}


def evaluate_seam(seam_map: SeamMap, truth: SeamTruth, tolerance_m: float = 0.002) -> dict:
    """metrics.json's ``seam`` block plus the per-point errors (``error_along_seam``) for plots."""
    true_pts, hidden, true_arc = _truth_curves(truth)
    step = float(np.median(np.linalg.norm(np.diff(true_pts, axis=0), axis=1)))
    visible_length, hidden_length = step * float((~hidden).sum()), step * float(hidden.sum())
    estimate = seam_map.points_m
    if not len(estimate):
        return {"rmse_mm": None, "max_error_mm": None, "trusted_rmse_mm": None, "completeness": 0.0, "precision": None,
                "n_points": 0,
                "visible_length_m": visible_length, "hidden_length_m": hidden_length, "error_along_seam": [],
                **seam_verdicts(seam_map, np.zeros(0))}
    error, nearest = cKDTree(true_pts).query(estimate)
    dense_estimate = np.concatenate([densify(s.points_m, s.closed, 2.5e-4) for s in seam_map.seams])
    gap = cKDTree(dense_estimate).query(true_pts[~hidden])[0]
    # the seams localize trusted, which the scan plan takes (it leaves the others out)
    trusted = np.concatenate([np.full(len(s.points_m), s.confidence is None or s.confidence.trusted)
                              for s in seam_map.seams])
    return {"rmse_mm": float(np.sqrt(np.mean(error**2)) * 1000), "max_error_mm": float(error.max() * 1000),
            "median_error_mm": float(np.median(error) * 1000),
            "trusted_rmse_mm": float(np.sqrt(np.mean(error[trusted] ** 2)) * 1000) if trusted.any() else None,
            "completeness": float(np.mean(gap <= tolerance_m)), "precision": float(np.mean(error <= tolerance_m)),
            "tolerance_mm": tolerance_m * 1000, "n_points": int(len(estimate)),
            "visible_length_m": visible_length, "hidden_length_m": hidden_length,
            "error_along_seam": np.column_stack([true_arc[nearest], error * 1000]).round(4).tolist(),
            **seam_verdicts(seam_map, error)}


def evaluate_seam_files(capture_dir: Path, seam_map: SeamMap) -> dict:
    return evaluate_seam(seam_map, read_seam_csv(Path(capture_dir) / "gt" / "seam.csv"))


def plot_error_along_seam(evaluations: dict[str, dict], path: Path) -> None:
    """One PNG: the error of every estimated point against its position along the true seam."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.2), dpi=110)
    for label, evaluation in evaluations.items():
        data = np.asarray(evaluation.get("error_along_seam") or np.zeros((0, 2)))
        if len(data):
            order = np.argsort(data[:, 0])
            ax.plot(data[order, 0] * 1000, data[order, 1], ".", ms=2,
                    label=f"{label}: RMSE {evaluation['rmse_mm']:.2f} mm")
    ax.set_xlabel("position along the true seam [mm]")
    ax.set_ylabel("distance to the true seam [mm]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
