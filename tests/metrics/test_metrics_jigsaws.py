"""The indicators on the real JIGSAWS knot-tying release (skipped when it is absent)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surgpath.metrics import INDICATOR_KEYS, compute_indicators
from surgpath.trajectory import Trajectory

pytestmark = pytest.mark.jigsaws


def load_left_tooltips(root) -> dict[str, list[Trajectory]]:
    """Slave-left tool-tip xyz (columns 39-41) of every knot-tying trial, by skill letter."""
    task = root / "Knot_Tying"
    letters = {}
    for line in (task / "meta_file_Knot_Tying.txt").read_text().splitlines():
        parts = line.split()
        if len(parts) >= 2:
            letters[parts[0]] = parts[1]
    out: dict[str, list[Trajectory]] = {"E": [], "I": [], "N": []}
    for f in sorted((task / "kinematics" / "AllGestures").glob("*.txt")):
        if f.stem not in letters or f.stat().st_size == 0:
            continue
        xyz = np.loadtxt(f)[:, 38:41]
        out[letters[f.stem]].append(Trajectory(xyz, ("x", "y", "z"), rate=30.0, units="m"))
    return out


def test_experts_move_in_fewer_submovements_and_reversals(jigsaws_root):
    groups = load_left_tooltips(jigsaws_root)
    assert len(groups["E"]) >= 5 and len(groups["N"]) >= 5
    values = {lab: [compute_indicators(t) for t in trajs] for lab, trajs in groups.items()}
    for lst in values.values():
        for ind in lst:
            assert tuple(ind) == INDICATOR_KEYS
            assert all(math.isfinite(v) for v in ind.values())

    def median(lab: str, key: str) -> float:
        return float(np.median([ind[key] for ind in values[lab]]))

    # the field's standard findings, visible in this release (left arm, median per group)
    assert median("E", "submovements") < median("N", "submovements")
    assert median("E", "back_and_forth") < median("N", "back_and_forth")
    assert median("E", "sparc") > median("N", "sparc")
