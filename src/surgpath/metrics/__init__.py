"""Model-free motion indicators (DESIGN.md §5): smoothness, tremor, entropy, path, intent.

Pure numpy/scipy functions on arrays, plus two aggregates on :class:`~surgpath.Trajectory`:
:func:`compute_indicators` (the ``surgpath metrics`` keys) and :func:`compare_paths`
(intent deviation of a suggested path from the trainee's); :func:`arm_indicators` joins the
indicators of a path with several instruments, each measured on its own.
"""

from surgpath.metrics.arms import (
    ARM_COMBINATION,
    arm_indicators,
    arm_voluntary_path_length,
    arm_voluntary_sparc,
    instrument_arms,
)
from surgpath.metrics.entropy import normalised_entropy, sample_entropy, spectral_entropy
from surgpath.metrics.indicators import (
    INDICATOR_KEYS,
    INDICATORS,
    IndicatorInfo,
    compare_paths,
    compute_indicators,
    voluntary_path_length,
    voluntary_sparc,
)
from surgpath.metrics.intent import (
    centre_offset,
    circularity,
    dtw_distance,
    fit_circle,
    point_deviation,
)
from surgpath.metrics.kinematics import (
    lowpass,
    speed,
    speed_scale,
    velocity,
    voluntary_positions,
)
from surgpath.metrics.path import (
    back_and_forth,
    count_submovements,
    divider_points,
    idle_fraction,
    path_length,
)
from surgpath.metrics.smoothness import (
    dimensionless_jerk,
    ldlj,
    sparc,
    spectral_smoothness,
    speed_energy,
)
from surgpath.metrics.tremor import band_power, tremor_power_ratio

__all__ = [
    "ARM_COMBINATION",
    "INDICATORS",
    "INDICATOR_KEYS",
    "IndicatorInfo",
    "arm_indicators",
    "arm_voluntary_path_length",
    "arm_voluntary_sparc",
    "back_and_forth",
    "band_power",
    "centre_offset",
    "circularity",
    "compare_paths",
    "compute_indicators",
    "count_submovements",
    "dimensionless_jerk",
    "divider_points",
    "dtw_distance",
    "fit_circle",
    "idle_fraction",
    "instrument_arms",
    "ldlj",
    "lowpass",
    "normalised_entropy",
    "path_length",
    "point_deviation",
    "sample_entropy",
    "sparc",
    "spectral_entropy",
    "spectral_smoothness",
    "speed",
    "speed_energy",
    "speed_scale",
    "tremor_power_ratio",
    "velocity",
    "voluntary_path_length",
    "voluntary_positions",
    "voluntary_sparc",
]
