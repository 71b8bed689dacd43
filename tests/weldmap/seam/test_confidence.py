"""The seam map's own confidence: a seam on the weld every view shows is trusted, one a bead's
width beside it is not and says why; auto lifting never passes a seam over for an empty map; the
scan plan leaves untrusted seams out and refuses a map of them without force; the evaluation counts confident wrong seams.
Synthetic views of a U-shaped seam (test_seam.py's), so the right answer is known exactly."""

from __future__ import annotations

import numpy as np
import pytest

from weldmap.errors import UntrustedSeamError
from weldmap.eval.seam_eval import densify, evaluate_seam
from weldmap.io.ground_truth import SeamTruth
from weldmap.io.seam_map import SeamConfidence, SeamMap, SeamPolyline, read_seam_json, write_seam_json
from weldmap.localization import choose_lifting
from weldmap.scanplan import plan_scan
from weldmap.seam.confidence import Evidence, TrustOptions, assess
from weldmap.seam.fuse import FusionOptions, multiview_support

from .test_seam import U_SEAM, _masks, _projected_lines, _table_views_and_depths, _views

VIEWS = _views(6)
MASKS = _masks(VIEWS)
EVIDENCE = Evidence(VIEWS, {n: m.astype(np.float32) for n, m in MASKS.items()}, MASKS,
                    {n: np.concatenate([line.points_px for line in pieces])
                     for n, pieces in _projected_lines(VIEWS).items()}, {}, 0.004)


def _seam(points_m: np.ndarray) -> SeamPolyline:
    support, seeing = multiview_support(points_m, VIEWS, MASKS, {}, FusionOptions())
    return SeamPolyline(points_m, False, support, support / np.maximum(seeing, 1), np.zeros(len(points_m)))


TRUE = densify(U_SEAM, closed=False, step_m=0.001)
BESIDE = TRUE + [0.0, 0.0, 0.012]  # 12 mm up the part: about 20 px off every view's bead
LINE = densify(np.array([[0.0, -0.05, 0.02], [0.0, 0.05, 0.02]]), closed=False, step_m=0.001)


def test_a_seam_on_the_weld_is_trusted_and_one_beside_it_is_not():
    other = SeamMap((_seam(TRUE + [0.0005, 0.0, 0.0]),), "depth")  # a second lifting, half a mm away
    right = assess(SeamMap((_seam(TRUE),), "triangulation"), [other], EVIDENCE).seams[0]
    assert right.confidence.trusted, right.confidence.reasons
    assert right.confidence.support_views == 6 and right.confidence.lifting_agreement == 1.0
    assert np.nanmedian(right.reprojection_px) < 1.0 and np.nanmedian(right.mask_probability) == 1.0
    wrong = assess(SeamMap((_seam(BESIDE),), "triangulation"), [other], EVIDENCE).seams[0]
    assert not wrong.confidence.trusted
    reasons = " ".join(wrong.confidence.reasons)
    assert "views support it" in reasons and "probability" in reasons and "another lifting" in reasons


def test_without_a_second_lifting_the_comparison_is_waived():
    alone = assess(SeamMap((_seam(TRUE),), "triangulation"), [SeamMap((), "depth")], EVIDENCE).seams[0]
    assert alone.confidence.trusted and np.isnan(alone.confidence.lifting_agreement)


def test_a_second_opinion_that_can_miss_a_bead_is_silent_where_it_has_no_seam():
    depth = SeamMap((_seam(TRUE),), "depth")
    fifth = SeamMap((_seam(TRUE[:len(TRUE) // 5] + [0.0005, 0.0, 0.0]),), "hybrid")  # matched a fifth of the bead
    strict = assess(depth, [fifth], EVIDENCE).seams[0]
    assert not strict.confidence.trusted and "another lifting" in " ".join(strict.confidence.reasons)
    silent = assess(depth, [fifth], EVIDENCE, absent_is_silent=True).seams[0]
    assert silent.confidence.trusted and silent.confidence.lifting_agreement > 0.8
    assert np.isnan(silent.lifting_offset_m).mean() > 0.7
    # where it has a seam near, a disagreement counts as before
    aside = SeamMap((_seam(TRUE + [0.005, 0.0, 0.0]),), "hybrid")  # 5 mm beside it
    disagreed = assess(depth, [aside], EVIDENCE, absent_is_silent=True).seams[0]
    assert not disagreed.confidence.trusted and disagreed.confidence.lifting_agreement == 0.0


def test_a_stricter_gate_turns_the_verdict():
    strict = TrustOptions(min_support_views=7)  # more views than there are
    seam = assess(SeamMap((_seam(TRUE),), "triangulation"), [], EVIDENCE, strict).seams[0]
    assert not seam.confidence.trusted and seam.confidence.reasons == ("6 views support it (at least 7)",)


def test_views_that_see_a_bead_at_a_grazing_angle_read_its_probability_only_where_their_masks_hold_it():
    """The bead on the table of test_seam.py's grazing test: two views above it find it, five
    6 deg over the table (84 deg from its normal) do not."""
    views, depths = _table_views_and_depths([80, 80, 6, 6, 6, 6, 6])
    bead = densify(np.array([[0.0, -0.02, 0.0], [0.0, 0.02, 0.0]]), False, 0.001)
    masks = {n: m if n in ("v0.png", "v1.png") else np.zeros_like(m) for n, m in _masks(views, bead[[0, -1]]).items()}
    lines = {n: np.concatenate([line.points_px for line in pieces])
             for n, pieces in _projected_lines(views, bead[[0, -1]]).items()}
    seam = SeamMap((SeamPolyline(bead, False, np.full(len(bead), 2), np.ones(len(bead)), np.zeros(len(bead))),), "depth")

    def probability(max_incidence_deg: float) -> float:
        evidence = Evidence(views, {n: m.astype(np.float32) for n, m in masks.items()}, masks, lines, depths, 0.004,
                            max_incidence_deg)
        return float(np.nanmedian(assess(seam, [], evidence).seams[0].mask_probability))

    assert probability(80.0) == 1.0
    assert probability(90.0) < TrustOptions().min_mask_probability  # the grazing views' zeros counted


def _verdict(trusted: bool) -> SeamConfidence:
    return SeamConfidence(trusted, () if trusted else ("a reason",), 5, 1.0, 0.9, 1.0, 1.0)


def _map(method: str, *seams: tuple[np.ndarray, bool]) -> SeamMap:
    return SeamMap(tuple(SeamPolyline(p, False, np.full(len(p), 5), np.ones(len(p)), np.zeros(len(p)),
                                      confidence=_verdict(t)) for p, t in seams), method)


def test_auto_lifting_prefers_the_hybrid_but_never_an_empty_map():
    seam = (TRUE, True)
    assert choose_lifting({"hybrid": _map("hybrid", seam), "depth": _map("depth", seam),
                           "triangulation": _map("triangulation", seam)}, has_depth=True) == "hybrid"
    assert choose_lifting({"hybrid": _map("hybrid"), "depth": _map("depth", seam),
                           "triangulation": _map("triangulation")}, has_depth=True) == "depth"
    # trusted seams outweigh longer untrusted ones; with none trusted the length decides
    assert choose_lifting({"hybrid": _map("hybrid", (TRUE, False)), "depth": _map("depth", (TRUE[:50], True)),
                           "triangulation": _map("triangulation")}, has_depth=True) == "depth"
    assert choose_lifting({"hybrid": _map("hybrid"), "depth": _map("depth"),
                           "triangulation": _map("triangulation", (TRUE, False))}, has_depth=True) == "triangulation"
    assert choose_lifting({m: _map(m) for m in ("hybrid", "depth", "triangulation")}, has_depth=False) == "triangulation"
    # a depth seam winding 1.5 mm either side of the bead is longer, but finds no seam the hybrid lacks
    winding = TRUE + np.outer(np.sin(np.arange(len(TRUE))), [0.0015, 0.0, 0.0])
    assert choose_lifting({"hybrid": _map("hybrid", (TRUE[5:-5], True)), "depth": _map("depth", (winding, True)),
                           "triangulation": _map("triangulation")}, has_depth=True) == "hybrid"
    # one that goes on where the hybrid stops does
    assert choose_lifting({"hybrid": _map("hybrid", (TRUE[:len(TRUE) // 2], True)), "depth": _map("depth", seam),
                           "triangulation": _map("triangulation")}, has_depth=True) == "depth"
    # but not where the hybrid's own seam goes on, flagged: it found the weld there too
    assert choose_lifting({"hybrid": _map("hybrid", (TRUE[:len(TRUE) // 2], True), (TRUE[len(TRUE) // 2:], False)),
                           "depth": _map("depth", seam), "triangulation": _map("triangulation")},
                          has_depth=True) == "hybrid"
    # and so it does beside a second seam both found whole: each seam is judged on its own
    second = TRUE + [0.3, 0.0, 0.0]
    assert choose_lifting({"hybrid": _map("hybrid", (TRUE[:len(TRUE) * 2 // 3], True), (second, True)),
                           "depth": _map("depth", seam, (second, True)),
                           "triangulation": _map("triangulation")}, has_depth=True) == "depth"


def test_the_scan_plan_leaves_out_untrusted_seams_and_refuses_a_map_of_them_unless_forced():
    mixed = _map("hybrid", (LINE, True), (LINE + [0.2, 0, 0], False))
    plan = plan_scan(mixed)
    assert {s.seam_id for s in plan.segments} == {0}
    assert any("seam 1 " in w and "not trustworthy: a reason" in w and "left out" in w for w in plan.warnings)
    forced = plan_scan(mixed, force=True)
    assert {s.seam_id for s in forced.segments} == {0, 1} and any("not trustworthy" in w for w in forced.warnings)
    with pytest.raises(UntrustedSeamError, match="seam 0 .* not trustworthy: a reason.*--force"):
        plan_scan(_map("hybrid", (LINE, False)))
    assert len(plan_scan(_map("hybrid", (LINE, False)), force=True).segments) == 1
    n = len(LINE)  # a seam map without verdicts (one written by hand) is planned as it is
    assert len(plan_scan(SeamMap((SeamPolyline(LINE, False, np.ones(n), np.ones(n), np.zeros(n)),), "user")).segments)


def test_the_verdict_and_the_evidence_survive_seam_json(tmp_path):
    seam = assess(SeamMap((_seam(BESIDE),), "triangulation"), [SeamMap((_seam(TRUE),), "depth")], EVIDENCE)
    write_seam_json(seam, tmp_path / "seam.json")
    back = read_seam_json(tmp_path / "seam.json").seams[0]
    assert back.confidence.reasons == seam.seams[0].confidence.reasons and not back.confidence.trusted
    assert np.allclose(back.lifting_offset_m, seam.seams[0].lifting_offset_m, atol=1e-6)
    text = (tmp_path / "seam.json").read_text().replace('"lifting_offset_m": [', '"lifting_offset_m": [0.1, ', 1)
    (tmp_path / "bad.json").write_text(text)
    with pytest.raises(Exception, match="bad.json.*lifting_offset_m"):
        read_seam_json(tmp_path / "bad.json")


def test_the_evaluation_counts_wrong_seams_and_the_confident_ones():
    truth = SeamTruth(np.zeros(len(TRUE), int), TRUE, np.zeros(len(TRUE), bool))
    far = TRUE + [0.0, 0.0, 0.03]
    metrics = evaluate_seam(_map("hybrid", (TRUE, True), (far, True), (far + [0, 0, 0.01], False)), truth)
    assert (metrics["n_seams"], metrics["wrong_seams"], metrics["untrusted_seams"]) == (3, 2, 1)
    assert metrics["confident_wrong_seams"] == 1
    # the trusted seams' RMSE leaves out the flagged one, not the trusted wrong one
    from weldmap.eval.seam_eval import rmse_to_truth_mm

    assert metrics["trusted_rmse_mm"] == pytest.approx(rmse_to_truth_mm(np.vstack([TRUE, far]), truth), rel=1e-3)
    assert metrics["rmse_mm"] > metrics["trusted_rmse_mm"] > 10.0
    flagged = evaluate_seam(_map("hybrid", (far, False)), truth)
    assert flagged["trusted_rmse_mm"] is None and flagged["rmse_mm"] > 10.0


def test_a_weld_the_drawing_does_not_ask_for_is_not_trusted(tmp_path):
    # every view shows the same bead; the drawing's joint line lies 4 mm from its crown, or elsewhere
    from weldmap.io.seam_prior import SeamPrior

    seam_map = SeamMap((_seam(TRUE),), "triangulation")
    asked = assess(seam_map, [], EVIDENCE, drawing=SeamPrior((U_SEAM + [0.004, 0.0, 0.0],), 0.01)).seams[0]
    assert asked.confidence.trusted and asked.confidence.drawing_offset_m == pytest.approx(0.004, abs=3e-4)
    stray = assess(seam_map, [], EVIDENCE, drawing=SeamPrior((U_SEAM + [0.06, 0.0, 0.0],), 0.01)).seams[0]
    assert not stray.confidence.trusted and len(stray.confidence.reasons) == 1
    assert "60 mm from the drawing's weld lines" in stray.confidence.reasons[0]
    write_seam_json(SeamMap((stray,), "triangulation"), tmp_path / "seam.json")
    again = read_seam_json(tmp_path / "seam.json").seams[0].confidence
    assert again.reasons == stray.confidence.reasons and again.drawing_offset_m == pytest.approx(0.06, abs=1e-3)
    # without a drawing there is nothing to ask
    assert np.isnan(assess(seam_map, [], EVIDENCE).seams[0].confidence.drawing_offset_m)


def test_of_two_seams_along_one_line_of_the_drawing_the_nearer_is_the_weld_asked_for():
    # both within the drawing's 10 mm of its line, one 4 mm from it, the other beside it 8 mm off;
    # two pieces of the one weld, one after the other along the line, are both the weld asked for
    from weldmap.io.seam_prior import SeamPrior

    drawing = SeamPrior((U_SEAM + [0.004, 0.0, 0.0],), 0.01)
    beside = TRUE + [0.012, 0.0, 0.0]
    asked, other = assess(SeamMap((_seam(TRUE), _seam(beside)), "triangulation"), [], EVIDENCE,
                          drawing=drawing).seams
    assert asked.confidence.trusted and other.confidence.drawing_offset_m < drawing.uncertainty_m
    assert not other.confidence.trusted and "seam 0 follows the same stretch" in other.confidence.reasons[-1]
    half = len(TRUE) // 2
    pieces = assess(SeamMap((_seam(TRUE[:half]), _seam(TRUE[half:])), "triangulation"), [], EVIDENCE,
                    drawing=drawing).seams
    assert all(piece.confidence.trusted for piece in pieces)


def test_a_seam_that_runs_on_from_the_weld_asked_for_to_one_beside_it_is_cut_there():
    # localization joined the U-shaped weld to a second one 40 mm off it: the drawing asks for the U
    from weldmap.io.seam_prior import SeamPrior

    beside = TRUE[::-1] + [0.04, 0.0, 0.0]
    link = np.linspace(TRUE[-1], beside[0], 40)[1:-1]
    joined = np.vstack([TRUE, link, beside])
    pieces = assess(SeamMap((_seam(joined),), "triangulation"), [], EVIDENCE,
                    drawing=SeamPrior((U_SEAM + [0.004, 0.0, 0.0],), 0.01)).seams
    assert len(pieces) == 2 and not pieces[0].closed
    assert pieces[0].confidence.trusted and len(pieces[0].points_m) >= len(TRUE)
    assert not pieces[1].confidence.trusted
    assert any("mm from the drawing's weld lines" in reason for reason in pieces[1].confidence.reasons)
    # without a drawing it stays one seam
    assert len(assess(SeamMap((_seam(joined),), "triangulation"), [], EVIDENCE).seams) == 1
