"""Shared test fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

try:  # one intra-op thread per xdist worker: two workers on two cores, no oversubscription
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass

REPO = Path(__file__).resolve().parents[1]
JIGSAWS_ROOT = Path(os.environ.get("SURGPATH_JIGSAWS", REPO.parent / "shared" / "data" / "jigsaws"))


@pytest.fixture(scope="session")
def jigsaws_root() -> Path:
    """The real JIGSAWS release folder, or skip when it is not on this machine."""
    if not (JIGSAWS_ROOT / "Knot_Tying" / "kinematics" / "AllGestures").is_dir():
        pytest.skip(f"real JIGSAWS data not found at {JIGSAWS_ROOT} (set SURGPATH_JIGSAWS)")
    return JIGSAWS_ROOT
