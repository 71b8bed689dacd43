"""The localize stage: centrelines per mask, lifting to 3D both ways, fusion; writes the seam map.

Reads a run folder's ``reconstruction/`` (poses, intrinsics, depth maps) and ``masks/`` (weld
masks and probabilities), and writes ``seam.json`` and ``seam.ply`` with the method chosen by
``lifting`` plus, in ``localize/``, the seam map of each lifting method, the 2D centrelines and
``localize.json`` (counts, warnings, timings). The oracle switches swap in the simulation's
true poses or depth, for error budgets only; they need the capture folder.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np
from scipy.spatial import cKDTree

from weldmap.errors import InputFileError
from weldmap.io.masks import SEGMENT_REPORT, read_weld_probabilities
from weldmap.io.seam_map import SeamMap, untrusted_warnings, write_seam_json, write_seam_ply
from weldmap.io.seam_prior import SEAM_PRIOR_FILE, SeamPrior
from weldmap.io.stage_record import is_done, options_doc, stage_key, write_record
from weldmap.io.views import RegisteredImage, read_oracle_views, read_views
from weldmap.seam.behind_surfaces import drop_hidden_seams
from weldmap.seam.centerline import Centerline, CenterlineOptions, extract_centerlines, weld_mask
from weldmap.seam.confidence import Evidence, TrustOptions, assess
from weldmap.seam.fuse import FusionOptions, fuse
from weldmap.seam.hybrid import raise_to_surface, with_normals
from weldmap.seam.lift import DepthMap, TriangulationOptions, lift_by_triangulation, lift_with_depth
from weldmap.sfm.dense import read_depth_png

LIFTING_METHODS = ("depth", "triangulation", "hybrid")
SECOND_OPINION = {"depth": ("hybrid",), "triangulation": ("depth",), "hybrid": ("depth",)}
"""The lifting each method's seams are compared with: another route to the seam (the hybrid is the
triangulation raised to the depth surface, so it is compared with the depth maps' seam alone)."""
SILENT_SECOND_OPINION = {"depth"}
"""The methods whose second opinion is silent where it has no seam (``assess(absent_is_silent=)``):
the hybrid, the triangulation raised, matches centrelines between views and misses a bead where
the match is ambiguous (parallel beads); the depth maps cover every view's weld pixels, so where
the depth lifting has no seam near a hybrid or triangulated one, that counts against it (of the
seams 7-16 mm off the weld in five 20-part blocks, two hybrid ones failed no other gate but the
drawing's)."""
UNCOVERED_SHARE = 0.2
"""auto keeps the preferred lifting unless more than this share of the points of one of another's
seams lie farther than COVER_M from every point of it: the other found seam where it found none.
Each seam on its own: a web leaning 30 deg over its plate, the acute fillet's hybrid seam reached
79 of its 140 mm, and over both seams the depth lifting's points left uncovered came to 0.195."""
COVER_M = 0.005


def _uncovered(points_m: np.ndarray, by_m: np.ndarray) -> float:
    """The share of points farther than COVER_M from every point of by_m (1 where by_m is empty)."""
    if not len(points_m):
        return 0.0
    if not len(by_m):
        return 1.0
    return float(np.mean(cKDTree(by_m).query(points_m)[0] > COVER_M))


def choose_lifting(seam_maps: dict[str, SeamMap], has_depth: bool) -> str:
    """The method ``auto`` takes: in the order of preference (hybrid, depth, triangulation; the
    triangulation first without depth maps), the first that has a trusted seam and whose seams
    (flagged ones too) leave no more than UNCOVERED_SHARE of any of another method's trusted seams
    uncovered; failing that, the one leaving the least; with no trusted seam anywhere, the same
    over all seams, so a non-empty seam map is never passed over for an empty one. (Lengths would
    not do: a seam that winds within the bead, as depth-lifted seams can, is longer without
    reaching farther.)

    A method's flagged seams count where they reach: there it found the weld too, and another
    method trusted on that stretch is no better for it. On a butt-welded column the hybrid's two
    pieces of one ring were flagged (the segmenter's probability 0.47 and 0.49 along them) and the
    triangulation, its four seams trusted but 3-4 mm off, was taken: completeness 0.41 against the
    hybrid's 0.96 (trusted RMSE 1.95 against 0.77 mm). Over 91 other saved ci episodes the choice
    was the same either way."""
    order = ("hybrid", "depth", "triangulation") if has_depth else ("triangulation", "hybrid", "depth")
    reach = {m: np.concatenate([s.points_m for s in seam_maps[m].seams] or [np.zeros((0, 3))]) for m in order}
    for trusted_only in (True, False):
        seams = {m: [s.points_m for s in seam_maps[m].seams
                     if not trusted_only or s.confidence is None or s.confidence.trusted] for m in order}
        points = {m: np.concatenate(seams[m] or [np.zeros((0, 3))]) for m in order}
        if not any(len(p) for p in points.values()):
            continue
        leaves = {m: max((_uncovered(seam, reach[m]) for o in order if o != m for seam in seams[o]), default=0.0)
                  for m in order}
        fits = [m for m in order if len(points[m]) and leaves[m] <= UNCOVERED_SHARE]
        return fits[0] if fits else min(order, key=lambda m: (leaves[m], order.index(m)))
    return order[0]


@dataclass(frozen=True)
class LocalizeOptions:
    lifting: Literal["auto", "depth", "triangulation", "hybrid"] = "auto"
    """Which lifting gives seam.json; 'auto' chooses by the seams' evidence (``choose_lifting``):
    the hybrid (the triangulated seam raised to the depth maps' surface) unless another method's
    trusted seams reach where its own do not. All are always computed and kept."""
    poses: Literal["estimated", "oracle"] = "estimated"
    depth: Literal["estimated", "oracle"] = "estimated"
    capture: Path | None = None
    """Capture folder; needed only by the oracle switches and for its drawing (``seam_prior.json``)."""
    drawing: Path | None = None
    """The drawing's weld lines (a ``seam_prior.json``, marker frame) that every seam found is checked
    against: one lying farther from them than their uncertainty is not trusted (a weld the drawing
    does not ask for: a tack, an old repair, a look-alike). Default: the capture folder's, where
    ``capture`` is given and holds one; without a drawing the check is left out."""
    centerline: CenterlineOptions = field(default_factory=CenterlineOptions)
    triangulation: TriangulationOptions = field(default_factory=TriangulationOptions)
    fusion: FusionOptions = field(default_factory=FusionOptions)
    trust: TrustOptions = field(default_factory=TrustOptions)
    overwrite: bool = False


@dataclass(frozen=True)
class LocalizeResult:
    seam_maps: dict[str, SeamMap]
    chosen: str
    report: dict


def _read_depths(folder: Path, views: dict[str, RegisteredImage], distorted: bool) -> dict[str, DepthMap]:
    out = {}
    for name in views:
        path = folder / f"{Path(name).stem}.png"
        if path.is_file():
            out[name] = DepthMap(read_depth_png(path), distorted)
    return out


def _oracle_capture(options: LocalizeOptions) -> Path:
    if options.capture is None or not (Path(options.capture) / "gt").is_dir():
        raise InputFileError("oracle poses or depth need --capture pointing at a simulated capture folder (with gt/)")
    return Path(options.capture)


def _drawing_file(options: LocalizeOptions) -> Path | None:
    """The drawing the seams are checked against: the one named (which must exist), else the capture's."""
    if options.drawing is not None:
        if not Path(options.drawing).is_file():
            raise InputFileError(f"drawing {options.drawing} does not exist: give a seam_prior.json (the weld lines "
                                 "in the marker frame) or leave --drawing out")
        return Path(options.drawing)
    found = Path(options.capture) / SEAM_PRIOR_FILE if options.capture is not None else None
    return found if found is not None and found.is_file() else None


def _centerlines_doc(lines: dict[str, list[Centerline]]) -> dict:
    return {name: [{"points_px": np.round(line.points_px, 3).tolist(), "weight": np.round(line.weight, 3).tolist()}
                   for line in pieces] for name, pieces in lines.items()}


def localize(run_dir: Path, options: LocalizeOptions = LocalizeOptions()) -> LocalizeResult | None:
    """Run the stage; returns None when its outputs exist and overwrite is off."""
    run = Path(run_dir)
    out = run / "localize"
    rec = run / "reconstruction"
    # the reports of the stages before carry their own keys: a new reconstruction or new masks redo this one;
    # the capture folder counts by what the oracle switches read from it, not by where it lies
    inputs = [p for p in (rec / "reconstruction.json", run / "masks" / SEGMENT_REPORT) if p.is_file()]
    if options.poses == "oracle":
        truth = _oracle_capture(options)
        inputs.extend(p for p in (truth / "gt" / "poses.json", truth / "gt" / "scene.json", truth / "cameras.json")
                      if p.is_file())
    if options.depth == "oracle":
        inputs.extend(sorted((_oracle_capture(options) / "gt" / "depth").glob("*.png")))
    drawing_file = _drawing_file(options)
    if drawing_file is not None:
        inputs.append(drawing_file)
    key = stage_key(replace(options, capture=None, drawing=None), inputs)
    if (run / "seam.json").is_file() and is_done(out / "localize.json", key) and not options.overwrite:
        return None
    timings: dict[str, float] = {}
    started = time.perf_counter()
    views = read_oracle_views(_oracle_capture(options)) if options.poses == "oracle" else read_views(rec)
    probabilities, unmasked = read_weld_probabilities(run / "masks", sorted(views))
    warnings = []
    if unmasked:
        warnings.append(f"{len(unmasked)} registered images have no mask and are left out: {', '.join(unmasked)}")
    unregistered = sorted(p.name for p in (run / "masks").glob("*.png")
                          if not p.stem.endswith("_prob") and not any(Path(n).stem == p.stem for n in views))
    if unregistered:
        warnings.append(f"masks of {len(unregistered)} images the reconstruction did not register are ignored: "
                        f"{', '.join(unregistered)}")
    views = {n: v for n, v in views.items() if n in probabilities}
    if options.depth == "oracle":
        depths = _read_depths(_oracle_capture(options) / "gt" / "depth", views, distorted=True)
    else:
        depths = _read_depths(rec / "depth", views, distorted=False)
    masks = {n: weld_mask(p, options.centerline.threshold, options.centerline.low_threshold)
             for n, p in probabilities.items()}
    t = time.perf_counter()
    lines = {n: extract_centerlines(p, options.centerline, masks[n]) for n, p in probabilities.items()}
    timings["centerline"] = time.perf_counter() - t
    with_weld = [n for n, pieces in lines.items() if pieces]
    if not with_weld:
        warnings.append("no weld found in any image: the seam map is empty")
    lifted = {}
    t = time.perf_counter()
    lifted["depth"] = lift_with_depth(lines, views, depths)
    timings["lift_depth"] = time.perf_counter() - t
    t = time.perf_counter()
    lifted["triangulation"] = lift_by_triangulation(lines, views, options.triangulation)
    timings["lift_triangulation"] = time.perf_counter() - t
    seam_maps, fusion_info = {}, {}
    for method in ("depth", "triangulation"):
        t = time.perf_counter()
        seam_maps[method], fusion_info[method] = fuse(lifted[method], views, masks, depths, options.fusion)
        timings[f"fuse_{method}"] = time.perf_counter() - t
    t = time.perf_counter()
    seam_maps["hybrid"] = raise_to_surface(seam_maps["triangulation"], lifted["depth"], views, depths,
                                          options.fusion.window_m)
    for method in ("depth", "triangulation"):
        seam_maps[method] = with_normals(seam_maps[method], lifted["depth"], options.fusion.window_m)
    timings["hybrid"] = time.perf_counter() - t
    lifted["hybrid"] = lifted["triangulation"]
    fusion_info["hybrid"] = fusion_info["triangulation"]
    hidden = {}
    for method in LIFTING_METHODS:
        seam_maps[method], hidden[method] = drop_hidden_seams(seam_maps[method], views, depths,
                                                              options.fusion.occlusion_tolerance_m)
    t = time.perf_counter()
    evidence = Evidence(views, probabilities, masks,
                        {n: np.concatenate([line.points_px for line in pieces]) for n, pieces in lines.items() if pieces},
                        depths, options.fusion.occlusion_tolerance_m, options.fusion.max_incidence_deg)
    drawing = SeamPrior.from_json(drawing_file) if drawing_file is not None else None
    seam_maps = {method: assess(seam_map, [seam_maps[m] for m in SECOND_OPINION[method]], evidence, options.trust,
                                drawing, absent_is_silent=method in SILENT_SECOND_OPINION)
                 for method, seam_map in seam_maps.items()}
    timings["confidence"] = time.perf_counter() - t
    chosen = options.lifting
    if chosen == "auto":
        chosen = choose_lifting(seam_maps, has_depth=len(depths) >= 2)
        if chosen == "triangulation" and with_weld and len(depths) < 2:
            warnings.append("no depth maps: the seam map is the triangulated line between the bead's toes, about "
                            "a crown height below its crown; capture stereo partners (cell capture "
                            "--stereo-baseline-m) or give depth to lift it onto the bead")
    seam_map = seam_maps[chosen]
    warnings.extend(untrusted_warnings(seam_map))
    seam_map = SeamMap(seam_map.seams, seam_map.method, tuple(warnings) + seam_map.warnings)
    seam_maps[chosen] = seam_map
    for w in seam_map.warnings:
        if w not in warnings:
            warnings.append(w)
    out.mkdir(parents=True, exist_ok=True)
    for method, sm in seam_maps.items():
        write_seam_json(sm, out / f"seam_{method}.json")
    (out / "centerlines.json").write_text(json.dumps(_centerlines_doc(lines)) + "\n")
    write_seam_json(seam_map, run / "seam.json")
    write_seam_ply(seam_map, run / "seam.ply")
    timings["total"] = time.perf_counter() - started
    report = {
        "chosen": chosen, "n_views": len(views), "n_views_with_weld": len(with_weld),
        "n_depth_maps": len(depths), "poses": options.poses, "depth": options.depth,
        "lifted": {m: {"n_points": len(lifted[m]), **{k: v for k, v in fusion_info[m].items() if k != "warnings"},
                       "warnings": fusion_info[m].get("warnings", []),
                       "hidden_seams": [h.to_json() for h in hidden[m]],
                       "seams": [{"n_points": len(s.points_m), "closed": s.closed, "length_m": s.length_m,
                                  **({"confidence": s.confidence.to_json()} if s.confidence else {})}
                                 for s in seam_maps[m].seams]} for m in LIFTING_METHODS},
        "warnings": warnings, "timings": timings,
        "options": options_doc(options),
    }
    write_record(out / "localize.json", report, key)
    return LocalizeResult(seam_maps, chosen, report)
