"""Fixtures for the GUI tests: a rendered microscope video and a window with private settings."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

VIDEO_SECONDS = 5.0  # 125 frames at 25 fps: enough to track 100 and correct at 50


@pytest.fixture(scope="session")
def tiny_model() -> tuple:
    """A one-epoch 30 Hz FFT-CNN on four synthetic trials, with a novice and an expert trial."""
    from surgpath.data.synthetic import generate_trial
    from surgpath.skill import SkillNetConfig, TrainConfig
    from surgpath.skill.train import train_model

    trials = [generate_trial(s, seed=i, trial_id=f"t{i}") for i, s in enumerate((0.1, 0.9) * 2)]
    model = train_model(
        trials,
        np.array([0, 1, 0, 1]),
        config=SkillNetConfig(arch="fftcnn", window=64),
        train_config=TrainConfig(epochs=1, val_fraction=0.0),
    )
    return model, trials[0], trials[1]


@pytest.fixture(scope="session")
def eye_video(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    """A rendered 720x576 H.264 capsulorhexis video and its ground-truth table."""
    from surgpath.tracking.render import render_video

    folder = tmp_path_factory.mktemp("video")
    result = render_video(folder / "eye.mp4", seconds=VIDEO_SECONDS, seed=3, fps=25.0)
    return result.video_path, np.asarray(result.truth)


@pytest.fixture
def video_copy(eye_video: tuple[Path, np.ndarray], tmp_path: Path) -> tuple[Path, np.ndarray]:
    """A private copy of the video (its autosaved session lands beside it, in tmp_path)."""
    import shutil

    src, truth = eye_video
    dst = tmp_path / "case.mp4"
    shutil.copyfile(src, dst)
    return dst, truth


@pytest.fixture
def rendered_copy(eye_video: tuple[Path, np.ndarray], tmp_path: Path) -> tuple[Path, np.ndarray]:
    """A private copy of the rendered video *with* its sidecar ``eye.json`` (same stem: the
    sidecar names the video and holds its true pupil diameter), in ``tmp_path/rendered``."""
    import shutil

    src, truth = eye_video
    folder = tmp_path / "rendered"
    folder.mkdir()
    for name in ("eye.mp4", "eye.json"):
        shutil.copyfile(src.parent / name, folder / name)
    return folder / "eye.mp4", truth


@pytest.fixture
def settings_file(tmp_path: Path) -> Path:
    """An ini file for QSettings, so tests never touch the user's settings."""
    return tmp_path / "settings.ini"


@pytest.fixture
def make_window(qtbot, settings_file: Path):
    """Factory: a shown MainWindow with private settings (closed at teardown)."""
    from PySide6 import QtCore

    from surgpath.gui.main_window import MainWindow

    windows = []

    def factory(**kwargs):
        settings = QtCore.QSettings(str(settings_file), QtCore.QSettings.Format.IniFormat)
        w = MainWindow(settings=settings, **kwargs)
        qtbot.addWidget(w)
        w.resize(1500, 920)
        w.show()
        qtbot.waitExposed(w)
        windows.append(w)
        return w

    yield factory
    for w in windows:
        w.wait_for_jobs()
