"""Fixtures for the tracking tests: a small drawn scene video with ground truth."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from scene import truth_boxes, write_scene

N_FRAMES = 40


@pytest.fixture(scope="session")
def scene_video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 40-frame drawn scene (MJPG AVI) with ``<stem>.truth.csv``."""
    return write_scene(tmp_path_factory.mktemp("scene") / "scene.avi", n=N_FRAMES)


@pytest.fixture(scope="session")
def other_video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A different video (other noise seed) of the same size and length."""
    return write_scene(tmp_path_factory.mktemp("other") / "other.avi", n=N_FRAMES, seed=7)


@pytest.fixture(scope="session")
def scene_boxes() -> tuple:
    """Ground-truth ``(pupil_boxes, tool_boxes)`` of the scene."""
    return truth_boxes(N_FRAMES)


def box_text(b) -> str:
    """A box as the command line takes it (``x,y,w,h``, three decimals)."""
    return ",".join(f"{v:.3f}" for v in b)


@pytest.fixture
def boxes(scene_boxes):
    """The frame-0 pupil and tool boxes of the scene video, as command-line text."""
    pupil, tool = scene_boxes
    return box_text(pupil[0]), box_text(tool[0])


@pytest.fixture
def tracked(scene_video, boxes, tmp_path, capsys):
    """A session of the scene video tracked over its frames, and its trajectory CSV."""
    from surgpath.cli import main

    sess, out = tmp_path / "s.json", tmp_path / "a.csv"
    args = ["track", str(scene_video), "--pupil", boxes[0], "--tool", boxes[1]]
    assert main([*args, "--session", str(sess), "--out", str(out)]) == 0
    capsys.readouterr()
    return sess, out
