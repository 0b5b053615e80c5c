"""A suggestion made at the model's rate keeps its derived channels consistent on the
trainee's clock (session 25).

Before, the change of every channel was resampled back from the model's 30 Hz to the
trainee's 25 Hz, the speed among them: a speed is no linear function of its velocities, so
the suggestion's ``speed`` strayed from ``hypot(vx, vy)`` (0.012 mm/s on the demo's tracked
video). Oracle: the tracker's filter on the suggestion's own positions.
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.data.resampling import resample_trajectory
from surgpath.skill.store import load_model
from surgpath.tracking.kinematics import savgol_derivatives, trajectory_savgol_params
from surgpath.trajectory import read_trajectory
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.suggest import suggest


def test_derived_channels_of_a_25_hz_trainee_follow_its_suggested_positions(stream_files):
    model = load_model(stream_files["model"])
    base = resample_trajectory(read_trajectory(stream_files["novice"]), 25.0).select(["x", "y"])
    prov = {"kinematics": {"window_s": 0.3, "polyorder": 2}}
    base = base.with_meta(provenance=prov)
    w, p = trajectory_savgol_params(base)
    v, a = savgol_derivatives(base.data, base.rate, w, p)
    data = np.column_stack([base.data, v, a, np.hypot(v[:, 0], v[:, 1])])
    trainee = base.replace(data=data, channels=("x", "y", "vx", "vy", "ax", "ay", "speed"))
    expert = read_trajectory(stream_files["expert"])
    res = suggest(model, trainee, expert, 5.0, config=ConstructionConfig(steps=5))
    got = res.path
    assert got.rate == 25.0 and got.n_samples == trainee.n_samples
    pos = got.select(["x", "y"]).data
    v2, a2 = savgol_derivatives(pos, 25.0, w, p)
    np.testing.assert_allclose(got.select(["vx", "vy"]).data, v2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got.select(["ax", "ay"]).data, a2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got.channel("speed"), np.hypot(v2[:, 0], v2[:, 1]), rtol=1e-12)
    assert not np.allclose(pos, base.data)  # the construction did move the path
    assert res.resampled == {"novice_rate_hz": 25.0, "model_rate_hz": pytest.approx(30.0)}
