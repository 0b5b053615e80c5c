"""Audit s17: the rate inferred from rounded times, the sidecar's sample count, meta types."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.skill.skillmodel import resample_factors
from surgpath.trajectory import (
    SIDECAR_FORMAT,
    Trajectory,
    read_trajectory,
    sidecar_path,
    write_trajectory,
)


def _csv(path: Path, times: np.ndarray, decimals: int | None = None) -> Path:
    """A sidecar-less CSV of ``times`` (written with ``decimals``, or repr) and a moving x."""
    lines = ["frame,time_s,x,y"]
    for i, t in enumerate(times):
        cell = repr(float(t)) if decimals is None else f"{t:.{decimals}f}"
        lines.append(f"{i},{cell},{np.sin(i / 7):.6f},{np.cos(i / 5):.6f}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


# ----------------------------------------------------------------- inferred rate
@pytest.mark.parametrize("decimals", [6, 4, 3])
def test_30_hz_times_rounded_to_few_decimals_give_exactly_30(tmp_path: Path, decimals) -> None:
    # 1/median(diff) of these gives 30.0003, 30.03 and 30.30 Hz
    p = _csv(tmp_path / "t.csv", np.arange(600) / 30.0, decimals)
    assert read_trajectory(p).rate == 30.0


def test_full_precision_30_hz_times_give_a_clean_30(tmp_path: Path) -> None:
    # i / 30 at full precision: 1/median(diff) is 30.000000000000107
    p = _csv(tmp_path / "t.csv", np.arange(300) / 30.0)
    rate = read_trajectory(p).rate
    assert rate == 30.0
    assert repr(rate) == "30.0"


@pytest.mark.parametrize("decimals", [6, 4, None])
def test_a_genuine_29_97_hz_file_stays_29_97(tmp_path: Path, decimals) -> None:
    p = _csv(tmp_path / "t.csv", np.arange(900) / 29.97, decimals)
    assert read_trajectory(p).rate == 29.97


def test_gaps_where_tracking_was_lost_do_not_bias_the_rate(tmp_path: Path) -> None:
    keep = np.delete(np.arange(900), np.r_[40:46, 100:131, 500:502])
    p = _csv(tmp_path / "t.csv", keep / 25.0 + 3.0, 4)
    assert read_trajectory(p).rate == 25.0


def test_jitter_that_is_no_rounding_gives_the_least_squares_rate(tmp_path: Path) -> None:
    # times jittered by up to 2 ms (not a rounding, written at full precision): the rate is
    # that of the least-squares line through (i, t_i), within a few of its standard errors
    rng = np.random.default_rng(7)
    i = np.arange(900)
    times = i / 29.6735 + rng.uniform(-2e-3, 2e-3, i.size)
    p = _csv(tmp_path / "t.csv", times)
    (slope, icpt), cov = np.polyfit(i, times, 1, cov="unscaled")
    resid = times - (icpt + slope * i)
    se = np.sqrt(resid @ resid / (i.size - 2) * cov[0, 0])  # standard error of the slope
    rate = read_trajectory(p).rate
    assert abs(1.0 / rate - slope) <= 5 * se
    # this data tells the two apart: the median step is off by more than that
    assert abs(np.median(np.diff(times)) - slope) > 5 * se


def test_a_biased_median_step_does_not_set_the_rate(tmp_path: Path) -> None:
    # steps 30, 30, 40 ms repeated: the median step says 33.3 Hz; every third time is on
    # the 30 Hz grid and the others within 6.7 ms of it
    steps = np.tile([0.03, 0.03, 0.04], 100)
    p = _csv(tmp_path / "t.csv", np.concatenate([[0.0], np.cumsum(steps)]), 2)
    assert read_trajectory(p).rate == 30.0


def test_irregular_times_keep_the_median_step_rate(tmp_path: Path) -> None:
    # steps drawn at random from 20-50 ms are no grid: the rate stays 1 / median step
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.02, 0.05, 400))
    p = _csv(tmp_path / "t.csv", times)
    assert read_trajectory(p).rate == 1.0 / float(np.median(np.diff(times)))


def test_a_rounded_30_hz_csv_resamples_to_a_30_hz_model(tmp_path: Path) -> None:
    # `surgpath assess` refused: "cannot resample 30.0003 Hz to 30 Hz exactly"
    p = _csv(tmp_path / "ok.csv", np.arange(300) / 30.0, 6)
    assert resample_factors(read_trajectory(p).rate, 30.0) == (1, 1)


# ------------------------------------------------------------ sidecar n_samples
def _written(tmp_path: Path, n: int = 100) -> Path:
    t = Trajectory(np.c_[np.arange(n) * 0.5, np.arange(n) * 0.25], ("x", "y"), rate=30.0)
    return write_trajectory(t, tmp_path / "s.csv")


def test_the_writer_records_the_sample_count(tmp_path: Path) -> None:
    p = _written(tmp_path, 77)
    assert json.loads(sidecar_path(p).read_text())["n_samples"] == 77


@pytest.mark.parametrize("keep", [40, 99])
def test_a_truncated_csv_is_refused_naming_both_counts(tmp_path: Path, keep) -> None:
    p = _written(tmp_path)
    lines = p.read_text().splitlines(keepends=True)
    p.write_text("".join(lines[: keep + 1]))
    with pytest.raises(SurgpathInputError) as err:
        read_trajectory(p)
    msg = str(err.value)
    assert f"has {keep} samples" in msg and "says 100" in msg and "truncated" in msg
    assert "\n" not in msg


def test_a_csv_with_extra_rows_is_refused(tmp_path: Path) -> None:
    p = _written(tmp_path)
    with open(p, "a", encoding="utf-8") as fh:
        fh.write("100,3.3333333333333335,50.0,25.0\n")
    with pytest.raises(SurgpathInputError, match=r"has 101 samples but .*says 100"):
        read_trajectory(p)


def test_a_sidecar_without_a_sample_count_still_loads(tmp_path: Path) -> None:
    p = _written(tmp_path)
    sp = sidecar_path(p)
    side = json.loads(sp.read_text())
    del side["n_samples"]
    sp.write_text(json.dumps(side))
    assert read_trajectory(p).n_samples == 100


@pytest.mark.parametrize("bad", ["906", -1, 2.5, True])
def test_a_sample_count_that_is_no_count_is_refused(tmp_path: Path, bad) -> None:
    p = _written(tmp_path)
    sp = sidecar_path(p)
    sp.write_text(json.dumps({**json.loads(sp.read_text()), "n_samples": bad}))
    with pytest.raises(SurgpathInputError, match="'n_samples' must be a whole number") as err:
        read_trajectory(p)
    assert err.value.path == str(sp)


# ----------------------------------------------------------------- meta types
def _with_meta(tmp_path: Path, meta: dict) -> Path:
    p = _csv(tmp_path / "t.csv", np.arange(40) / 30.0)
    side = {"format": SIDECAR_FORMAT, "rate": 30.0, "units": "mm", "meta": meta}
    sidecar_path(p).write_text(json.dumps(side))
    return p


@pytest.mark.parametrize(
    ("meta", "field"),
    [
        ({"score": "high", "label": "expert"}, "score"),
        ({"trial_id": "t1", "provenance": ["made by hand"]}, "provenance"),
        ({"provenance": "by hand"}, "provenance"),
        ({"label": 3}, "label"),
        ({"subject": ["B"]}, "subject"),
        ({"task": {"name": "x"}}, "task"),
        ({"trial_id": 5}, "trial_id"),
        ({"skill": "good"}, "skill"),
        ({"score": True}, "score"),
        ({"trial_number": 2.5}, "trial_number"),
        ({"pupil_diameter_mm": -7}, "pupil_diameter_mm"),
        ({"grs_subscores": {"flow": "x"}}, "grs_subscores"),
    ],
)
def test_a_wrong_typed_meta_field_is_one_line_naming_it(tmp_path: Path, meta, field) -> None:
    p = _with_meta(tmp_path, meta)
    with pytest.raises(SurgpathInputError, match=rf"'meta\.{field}' must be") as err:
        read_trajectory(p)
    assert err.value.path == str(sidecar_path(p))
    assert "\n" not in str(err.value)


def test_null_known_fields_and_unknown_fields_of_any_type_load(tmp_path: Path) -> None:
    meta = {
        "score": None,
        "label": None,
        "grs_subscores": None,
        "provenance": {"made": "by hand"},
        "trial_number": 3,
        "score_note": ["anything"],
        "whatever": {"a": [1, "b"]},
    }
    t = read_trajectory(_with_meta(tmp_path, meta))
    assert t.score is None and t.meta["whatever"] == {"a": [1, "b"]}
    # and writing it again with more provenance keeps the earlier provenance
    out = write_trajectory(t, tmp_path / "out.csv", provenance={"step": "export"})
    side = json.loads(sidecar_path(out).read_text())
    assert side["meta"]["provenance"] == {"made": "by hand", "step": "export"}
