"""Every JSON file surgpath writes is strict JSON (session 25's QA pass).

Before, ``results.json`` and ``demo.json`` held bare ``NaN`` (34 in a small evaluation),
which a browser's ``JSON.parse`` and other strict parsers refuse. Oracle: Python's parser
made strict (``parse_constant`` refusing NaN and Infinity).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from surgpath.io_utils import atomic_write_json
from surgpath.tracking.evaluate import run_key


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_non_finite_numbers_are_written_as_null(tmp_path):
    obj = {
        "nan": float("nan"),
        "inf": [1.0, -math.inf],
        "arr": np.array([0.5, np.nan]),
        "np": np.float64("inf"),
        "int": np.int64(3),
        "tuple": (1, float("nan")),
    }
    atomic_write_json(tmp_path / "r.json", obj)
    got = _strict((tmp_path / "r.json").read_text())
    assert got == {"nan": None, "inf": [1.0, None], "arr": [0.5, None], "np": None,
                   "int": 3, "tuple": [1, None]}  # fmt: skip
    with pytest.raises(ValueError, match="not strict"):
        _strict('{"a": NaN}')  # the oracle does refuse what was written before


def test_a_tracker_report_read_back_is_ranked_as_before():
    lost = {"mean_error_px": None, "share_over_20px": 0.0, "fps": None}
    kept = {"mean_error_px": 3.0, "share_over_20px": 0.0, "fps": 50.0}
    assert run_key(lost) == run_key({**lost, "mean_error_px": math.nan, "fps": math.inf})
    assert sorted([lost, kept], key=run_key)[0] is kept
