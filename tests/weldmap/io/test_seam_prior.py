"""The drawing's weld lines: distances to them, and files that do not hold them refused by name."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from weldmap.errors import InputFileError
from weldmap.io.seam_prior import SeamPrior
from weldmap.localization import LocalizeOptions, _drawing_file


def test_distances_are_to_the_lines_not_to_their_vertices(tmp_path):
    prior = SeamPrior((np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]), np.array([[0.0, 0.05, 0.0]])), 0.01)
    d = prior.distance_m(np.array([[0.05, 0.003, 0.0], [0.0, 0.05, 0.004], [0.2, 0.0, 0.0]]))
    np.testing.assert_allclose(d, [0.003, 0.004, 0.1], atol=1e-4)
    prior.to_json(tmp_path / "seam_prior.json")
    again = SeamPrior.from_json(tmp_path / "seam_prior.json")
    assert again.uncertainty_m == 0.01 and all(np.allclose(a, b) for a, b in zip(again.polylines_m, prior.polylines_m))


@pytest.mark.parametrize("doc, says", [({"lines": []}, "not a seam prior"),
                                       ({"polylines": [[[0.0, 0.0]]]}, "not a seam prior"),
                                       ({"polylines": [[[0.0, "nan", 0.0]]]}, "non-finite"),
                                       ({"polylines": [[[0.0, 0.0, 0.0]]], "uncertainty_m": 0}, "uncertainty_m"),
                                       ({"polylines": [[[0.0, 0.0, 0.0]]], "frame": "robot_base"}, "frame")])
def test_a_file_that_is_not_a_drawing_is_refused_by_name(tmp_path, doc, says):
    path = tmp_path / "seam_prior.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(InputFileError, match=re.escape(str(path)) + ".*" + says):
        SeamPrior.from_json(path)


def test_localize_checks_against_the_drawing_named_else_the_captures(tmp_path):
    assert _drawing_file(LocalizeOptions(capture=tmp_path)) is None  # none: the check is left out
    (tmp_path / "seam_prior.json").write_text("{}")
    assert _drawing_file(LocalizeOptions(capture=tmp_path)) == tmp_path / "seam_prior.json"
    with pytest.raises(InputFileError, match="drawing .*missing.json does not exist"):
        _drawing_file(LocalizeOptions(capture=tmp_path, drawing=tmp_path / "missing.json"))
