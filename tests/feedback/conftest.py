"""Fixtures of the feedback-stream tests: a tiny guide model and two short synthetic paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from surgpath.data.synthetic import generate_trial
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.store import load_model, save_model
from surgpath.skill.train import train_model
from surgpath.trajectory import Trajectory, write_trajectory
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.guide import as_guide
from surgpath.transfer.online import OnlineConstructor
from surgpath.transfer.reference import build_reference

WINDOW = 32
N_SAMPLES = 180  # the streamed novice: a few updates with span 64, hop 32


@pytest.fixture(scope="session")
def stream_files(tmp_path_factory) -> dict[str, Path]:
    """A model folder (FFT-CNN, window 32, 1 epoch), an expert and a short novice CSV."""
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("stream")
    trials = [
        generate_trial(s, seed=sd, trial_id=f"T{sd}_{s}") for sd in (1, 2) for s in (0.05, 0.95)
    ]
    model = train_model(
        trials,
        np.array([0, 1, 0, 1]),
        SkillNetConfig(window=WINDOW, widths=(4, 4), latent=8, head_channels=4),
        train_config=TrainConfig(epochs=1, val_fraction=0.0),
    )
    save_model(model, root / "model")
    novice = generate_trial(0.05, seed=21, trial_id="N21")
    write_trajectory(novice.slice(0, N_SAMPLES), root / "N.csv")
    write_trajectory(generate_trial(0.95, seed=22, trial_id="E22"), root / "E.csv")
    bad = Trajectory(np.zeros((100, 2)), ("x", "z"), rate=30.0, units="mm")
    write_trajectory(bad, root / "E_xz.csv")
    return {
        "root": root,
        "model": root / "model",
        "novice": root / "N.csv",
        "expert": root / "E.csv",
        "expert_xz": root / "E_xz.csv",
    }


@pytest.fixture(scope="session")
def stream_parts(stream_files):
    """Guide, expert reference and novice trajectory, loaded as the CLI loads them."""
    from surgpath.trajectory import read_trajectory

    guide = as_guide(load_model(stream_files["model"]))
    expert = read_trajectory(stream_files["expert"])
    novice = read_trajectory(stream_files["novice"])
    return guide, build_reference(guide, [expert]), novice, expert


@pytest.fixture
def make_constructor(stream_parts):
    """``make_constructor(steps=3)``: a fresh online constructor, span 64, hop 32."""
    guide, reference, novice, _ = stream_parts

    def make(steps: int = 3) -> OnlineConstructor:
        return OnlineConstructor(
            guide, reference, novice, span=64, hop=32, config=ConstructionConfig(steps=steps)
        )

    return make
