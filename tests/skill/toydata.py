"""A tiny, fast toy data set for the skill tests: experts move smoothly, novices tremble.

Every trial is a slow circle-like motion (random phase, radius, speed); novices add a
9 Hz tremor of 3 % of the radius and jerky pauses, experts 0.3 %. The class is visible in
the spectrum by construction, which is the oracle the tests rely on.
"""

from __future__ import annotations

import numpy as np

from surgpath.trajectory import Trajectory


def toy_trial(expert: bool, seed: int, n: int = 300, rate: float = 30.0, **meta) -> Trajectory:
    """One toy trial (channels ``x, y``, mm)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    radius = rng.uniform(2.0, 3.0)
    w = rng.uniform(0.3, 0.6)
    phase = rng.uniform(0, 2 * np.pi)
    xy = radius * np.stack([np.cos(w * t + phase), np.sin(w * t + phase)], axis=1)
    amp = (0.003 if expert else 0.03) * radius
    f = rng.uniform(8.0, 10.0)
    xy += amp * np.stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t + 0.3)], axis=1)
    xy += rng.normal(0, 0.001 * radius, xy.shape)
    label = "expert" if expert else "novice"
    return Trajectory(xy, ("x", "y"), rate, units="mm", meta={"label": label, **meta})


def toy_dataset(
    n_subjects: int = 6, trials: int = 3, n: int = 300, seed: int = 0
) -> tuple[list[Trajectory], np.ndarray]:
    """Subjects alternate expert/novice; every subject has ``trials`` trials (numbers 1..)."""
    out, y = [], []
    for s in range(n_subjects):
        expert = s % 2 == 0
        for k in range(trials):
            out.append(
                toy_trial(
                    expert,
                    seed * 1000 + s * 50 + k,
                    n=n,
                    subject=f"S{s}",
                    trial_id=f"S{s}_T{k + 1}",
                    trial_number=k + 1,
                    task="toy",
                )
            )
            y.append(int(expert))
    return out, np.array(y)
