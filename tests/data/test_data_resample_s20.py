"""`surgpath data resample`: a trajectory CSV at another rate, against independent oracles.

The oracles are analytic signals (a sine of known frequency and amplitude, a straight line)
evaluated at the times the output must have (``t0 + i / HZ``), and the tolerance comes from
the filter's design, not from a run: ``scipy.signal.resample_poly`` uses a Kaiser window of
beta 5 (its documented default), whose stopband attenuation, by Kaiser's formula
``beta = 0.1102 (A - 8.7)``, is ``A = 54.1 dB``, i.e. a ripple ``delta = 10**(-A/20)``
(2.0e-3) in the passband and as much leakage from the stopband: a sine well inside the band
comes back within ``2 delta`` of its amplitude, per resampling. The filter is
``H max(up, down)`` taps either side at ``up`` times the input's rate (``H`` is scipy's 10,
or :data:`surgpath.skill.skillmodel.RESAMPLE_HALF_LENGTH` where the models set a longer
filter), so samples closer to an end than that are edge samples (the padding), left out of
"the interior".
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shlex
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.data.resampling import (
    MAX_OUTPUT_SAMPLES,
    RESAMPLED_KIND,
    check_resample_out,
    earlier_resampled,
    resample_trajectory,
)
from surgpath.errors import SurgpathInputError
from surgpath.skill import skillmodel
from surgpath.trajectory import Trajectory, read_trajectory, sidecar_path, write_trajectory

KAISER_BETA = 5.0  # scipy.signal.resample_poly's default window ("kaiser", 5.0)
ATTENUATION_DB = KAISER_BETA / 0.1102 + 8.7  # Kaiser's formula, inverted (A > 50 dB)
DELTA = 10 ** (-ATTENUATION_DB / 20)  # passband ripple = stopband leakage, 2.0e-3
# resample_poly: 10 * max(up, down) taps either side, unless the models' filter is longer
HALF_TAPS = getattr(skillmodel, "RESAMPLE_HALF_LENGTH", 10)


def _edge_s(rate_in: float, up: int, down: int) -> float:
    """How far from an end (s) the filter reaches the padding: its half length."""
    return HALF_TAPS * max(up, down) / (up * rate_in)


def _write(
    path: Path,
    data: np.ndarray,
    channels: tuple[str, ...],
    rate: float,
    times: np.ndarray | None = None,
    frames: np.ndarray | None = None,
    units: str = "mm",
    meta: dict | None = None,
) -> Path:
    traj = Trajectory(
        data, channels, rate, times=times, frames=frames, units=units, meta=meta or {}
    )
    return write_trajectory(traj, path)


def _sine_file(tmp: Path, rate: float = 25.0, seconds: float = 10.0, t0: float = 4.8) -> Path:
    """x: a 1.5 Hz sine of amplitude 2 on 400 (px-like positions), y: a line, from t0."""
    n = round(seconds * rate)
    t = t0 + np.arange(n) / rate
    x = 400.0 + 2.0 * np.sin(2 * np.pi * 1.5 * (t - t0) + 0.3)
    y = -2.0 + 0.5 * (t - t0)
    meta = {
        "trial_id": "eye",
        "subject": "S9",
        "label": "novice",
        "source": "video",
        "pupil_diameter_mm": 11.0,
        "provenance": {"video_sha256": "ab" * 32, "trackers": {"tool": "csrt"}, "fps": rate},
    }
    frames = 120 + np.arange(n)  # a video's frames, from frame 120
    return _write(tmp / "in.csv", np.c_[x, y], ("x", "y"), rate, t, frames, "px", meta)


def _tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (links as their targets' names) and its bytes."""
    out: dict[str, bytes] = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        if p.is_symlink():
            out[rel] = b"-> " + os.readlink(p).encode()
        elif p.is_file():
            out[rel] = p.read_bytes()
    return out


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in cap.err, cap.err
    assert cap.out == ""  # not even with --json
    assert err[0].startswith("surgpath: error: ")
    return err[0]


def _resample(src: Path, rate: float | str, out: Path, *extra: str) -> list[str]:
    return ["data", "resample", str(src), "--rate", str(rate), "--out", str(out), *extra]


# ---------------------------------------------------------------------- help
def test_help_has_examples_and_says_the_frames_are_renumbered(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["data", "resample", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "examples:" in text and "surgpath data resample " in text
    assert "frames are renumbered from 0" in text and "frame numbers of a video" in text
    assert "--rate HZ" in text and "--out OUT.csv" in text


def test_the_data_group_lists_resample(capsys):
    with pytest.raises(SystemExit):
        main(["data", "--help"])
    assert "resample" in capsys.readouterr().out


# ---------------------------------------------------------------------- oracles
def test_a_sine_from_25_to_30_hz_keeps_its_frequency_and_amplitude(tmp_path, capsys):
    src, out = _sine_file(tmp_path), tmp_path / "out.csv"
    assert main(_resample(src, 30, out)) == 0
    capsys.readouterr()
    r = read_trajectory(out)
    t0 = 4.8
    t = r.times - t0
    inside = (t > _edge_s(25.0, 6, 5)) & (t < 250 / 25.0 - 1 / 25.0 - _edge_s(25.0, 6, 5))
    assert inside.sum() > 200  # most of the 10 s
    truth = 400.0 + 2.0 * np.sin(2 * np.pi * 1.5 * t + 0.3)
    err = np.abs(r.channel("x") - truth)[inside]
    assert err.max() <= 2 * DELTA * 2.0, err.max()
    # the frequency, from its zero crossings alone (linear interpolation between samples)
    wave = r.channel("x")[inside] - 400.0
    tt = t[inside]
    k = np.flatnonzero(np.sign(wave[:-1]) != np.sign(wave[1:]))
    crossings = tt[k] - wave[k] * (tt[k + 1] - tt[k]) / (wave[k + 1] - wave[k])
    freq = (len(crossings) - 1) / 2 / (crossings[-1] - crossings[0])
    assert freq == pytest.approx(1.5, rel=1e-3)
    # the amplitude, from a least-squares fit of a 1.5 Hz sine and cosine
    basis = np.c_[np.sin(2 * np.pi * 1.5 * tt), np.cos(2 * np.pi * 1.5 * tt), np.ones_like(tt)]
    coef, *_ = np.linalg.lstsq(basis, r.channel("x")[inside], rcond=None)
    assert math.hypot(coef[0], coef[1]) == pytest.approx(2.0, abs=2 * DELTA * 2.0)


@pytest.mark.parametrize(("rate_in", "rate"), [(25.0, 30.0), (30.0, 25.0), (10.0, 100.0)])
def test_a_straight_line_stays_a_line_to_the_ends(tmp_path, rate_in, rate, capsys):
    n = 80
    t = 1.0 + np.arange(n) / rate_in
    data = np.c_[400.0 + 3.0 * t, -2.0 + 0.5 * t, np.full(n, 7.25)]
    src = _write(tmp_path / "line.csv", data, ("x", "y", "gripper"), rate_in, t)
    out = tmp_path / "out.csv"
    assert main(_resample(src, rate, out)) == 0
    capsys.readouterr()
    r = read_trajectory(out)
    truth = np.c_[400.0 + 3.0 * r.times, -2.0 + 0.5 * r.times, np.full(r.n_samples, 7.25)]
    # every sample, the edges included: only float rounding (of 400-odd: 1e-13)
    np.testing.assert_allclose(r.data, truth, rtol=0, atol=1e-9)


def test_two_samples_are_enough_and_give_the_line(tmp_path, capsys):
    src = _write(tmp_path / "two.csv", np.array([[0.0, 1.0], [1.0, 3.0]]), ("x", "y"), 25.0)
    out = tmp_path / "out.csv"
    assert main(_resample(src, 30, out)) == 0
    capsys.readouterr()
    r = read_trajectory(out)
    assert r.n_samples == 3  # ceil(2 * 6 / 5)
    np.testing.assert_allclose(r.data, np.c_[25 * r.times, 1 + 50 * r.times], atol=1e-12)


def test_times_rate_frames_and_metadata_of_the_output(tmp_path, capsys):
    src, out = _sine_file(tmp_path), tmp_path / "out.csv"
    assert main(_resample(src, 30, out)) == 0
    line = capsys.readouterr().out.strip()
    assert (
        line == f"wrote {out} (250 samples at 25 Hz -> 300 at 30 Hz, x,y; frames renumbered from 0)"
    )
    r = read_trajectory(out)
    assert r.rate == 30.0 and r.n_samples == math.ceil(250 * 30 / 25)
    np.testing.assert_allclose(r.times, 4.8 + np.arange(300) / 30.0, rtol=0, atol=1e-12)
    assert r.frames.tolist() == list(range(300))  # not the video's 120..
    assert r.channels == ("x", "y") and r.units == "px"
    for key, value in {
        "trial_id": "eye",
        "subject": "S9",
        "label": "novice",
        "source": "video",
        "pupil_diameter_mm": 11.0,
    }.items():
        assert r.meta[key] == value
    side = json.loads(sidecar_path(out).read_text())
    assert side["rate"] == 30.0 and side["n_samples"] == 300 and side["channels"] == ["x", "y"]


def test_the_sidecar_records_where_it_came_from(tmp_path, capsys):
    src, out = _sine_file(tmp_path), tmp_path / "out.csv"
    argv = _resample(src, 30, out)
    assert main(argv) == 0
    capsys.readouterr()
    prov = json.loads(sidecar_path(out).read_text())["meta"]["provenance"]
    assert prov["kind"] == RESAMPLED_KIND
    assert prov["command"] == "surgpath " + shlex.join(argv)
    assert prov["input_file"] == str(src.resolve())
    assert prov["input_sha256"] == hashlib.sha256(src.read_bytes()).hexdigest()
    assert prov["input_rate"] == 25.0 and prov["rate"] == 30.0
    assert prov["input_samples"] == 250 and prov["samples"] == 300
    assert prov["input_frames"] == [120, 369] and prov["input_first_time"] == 4.8
    assert "resample_poly" in prov["method"] and "line" in prov["method"]
    assert {"python", "surgpath", "numpy", "scipy"} <= set(prov["versions"])
    # the input's own provenance is kept apart: the output is no tracked video's path
    assert prov["input_provenance"]["video_sha256"] == "ab" * 32
    assert "video_sha256" not in prov and "trackers" not in prov
    from surgpath.tracking.kinematics import earlier_tracked

    assert earlier_tracked(out) != ""


def test_a_round_trip_30_25_30_comes_back_in_the_interior(tmp_path, capsys):
    n, rate = 600, 30.0
    t = np.arange(n) / rate
    amps = (1.5, 0.4)  # 0.8 Hz and 3 Hz, well inside 12.5 Hz
    x = 5.0 + amps[0] * np.sin(2 * np.pi * 0.8 * t) + amps[1] * np.sin(2 * np.pi * 3.0 * t + 1)
    y = np.cos(2 * np.pi * 0.5 * t)
    src = _write(tmp_path / "a.csv", np.c_[x, y], ("x", "y"), rate)
    mid, back = tmp_path / "b.csv", tmp_path / "c.csv"
    assert main(_resample(src, 25, mid)) == 0
    assert main(_resample(mid, 30, back)) == 0
    capsys.readouterr()
    r = read_trajectory(back)
    assert r.n_samples == n and r.rate == 30.0
    np.testing.assert_allclose(r.times, t, atol=1e-12)
    edge = _edge_s(30.0, 5, 6) + _edge_s(25.0, 6, 5)  # both passes' reach
    inside = (t > edge) & (t < t[-1] - edge)
    tol = 2 * (2 * DELTA) * sum(amps)  # two passes
    assert np.abs(r.channel("x") - x)[inside].max() <= tol
    assert np.abs(r.channel("y") - y)[inside].max() <= 2 * (2 * DELTA)


def test_the_samples_are_the_skill_models_resampling(tmp_path):
    # one filter for the models and for the user: surgpath.skill.skillmodel.resample's own
    # samples, to the bit (the oracles above check what that filter does)
    from surgpath.skill.skillmodel import resample

    t = 2.0 + np.arange(200) / 30.0
    data = np.c_[300.0 + np.sin(2 * np.pi * 0.7 * t), np.cos(t) - 0.1 * t]
    got = resample_trajectory(Trajectory(data, ("x", "y"), 30.0, times=t), 25.0)
    np.testing.assert_array_equal(got.data, resample(data, 30.0, 25.0))
    assert got.times[0] == 2.0


@pytest.mark.parametrize(("rate_in", "rate"), [(10.0, 100.0), (29.97, 30.0), (1000.0, 30.0)])
def test_any_exact_ratio_is_accepted_beyond_the_models_2x(tmp_path, rate_in, rate, capsys):
    n = 300
    t = np.arange(n) / rate_in
    src = _write(tmp_path / "in.csv", np.c_[np.sin(t), np.cos(t)], ("x", "y"), rate_in)
    out = tmp_path / "out.csv"
    assert main(_resample(src, rate, out, "--json")) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["rate_in"] == rate_in and rep["rate"] == rate
    assert read_trajectory(out).rate == rate


def test_json_is_one_object(tmp_path, capsys):
    src, out = _sine_file(tmp_path), tmp_path / "out.csv"
    assert main(_resample(src, 30, out, "--json")) == 0
    cap = capsys.readouterr()
    rep = json.loads(cap.out)
    assert rep == {
        "in": str(src),
        "out": str(out),
        "rate_in": 25.0,
        "rate": 30.0,
        "n_samples_in": 250,
        "n_samples": 300,
        "channels": ["x", "y"],
        "units": "px",
        "first_time": 4.8,
        "uneven_times": False,
        "notes": [],
    }
    assert cap.err == ""


@pytest.mark.parametrize(
    ("rate_in", "rate", "note"),
    [(30.0, 20.0, "part of the tremor band 6-12 Hz"), (30.0, 10.0, "all of the tremor band")],
)
def test_a_note_says_when_the_tremor_band_is_lost(tmp_path, rate_in, rate, note, capsys):
    t = np.arange(300) / rate_in
    src = _write(tmp_path / "in.csv", np.c_[np.sin(t), t], ("x", "y"), rate_in)
    out = tmp_path / "out.csv"
    assert main(_resample(src, rate, out, "--json")) == 0
    cap = capsys.readouterr()
    (line,) = cap.err.strip().splitlines()
    assert line.startswith("surgpath: note: ") and note in line
    assert f"up to {rate / 2:g} Hz" in line and "surgpath metrics" in line
    assert json.loads(cap.out)["notes"] == [line.removeprefix("surgpath: note: ")]


@pytest.mark.parametrize(("rate_in", "rate"), [(30.0, 25.0), (20.0, 22.0), (100.0, 24.0)])
def test_no_note_while_the_band_is_kept_or_was_never_there(tmp_path, rate_in, rate, capsys):
    t = np.arange(300) / rate_in
    src = _write(tmp_path / "in.csv", np.c_[np.sin(t), t], ("x", "y"), rate_in)
    assert main(_resample(src, rate, tmp_path / "out.csv")) == 0
    assert capsys.readouterr().err == ""


# ---------------------------------------------------------------------- refusals
def _gappy(tmp: Path) -> Path:
    t = np.arange(100) / 25.0
    data = np.c_[np.sin(t), np.cos(t)]
    data[40:43] = np.nan  # a tracker lost the target: empty cells
    return _write(tmp / "in.csv", data, ("x", "y"), 25.0)


def _infinite(tmp: Path) -> Path:
    src = _write(tmp / "in.csv", np.c_[np.arange(50.0), np.zeros(50)], ("x", "y"), 25.0)
    lines = src.read_text().splitlines()
    cells = lines[9].split(",")
    cells[2] = "inf"
    lines[9] = ",".join(cells)
    src.write_text("\n".join(lines) + "\n")
    return src


def _dropped_rows(tmp: Path) -> Path:
    t = np.delete(np.arange(100) / 25.0, [50, 51, 52])
    return _write(tmp / "in.csv", np.c_[np.sin(t), t], ("x", "y"), 25.0, t)


def _plain(tmp: Path, n: int = 100, rate: float = 25.0) -> Path:
    t = np.arange(n) / rate
    return _write(tmp / "in.csv", np.c_[np.sin(t), t], ("x", "y"), rate)


REFUSED = {
    "NaN rows": (_gappy, "30", "out.csv", "3 of 100 samples are empty or NaN"),
    "an infinite cell": (_infinite, "30", "out.csv", "'inf' is infinite"),
    "rows dropped": (_dropped_rows, "30", "out.csv", "not one regular run at 25 Hz"),
    "a rate under 1 Hz": (_plain, "0.5", "out.csv", "--rate must be from 1 to 100000 Hz"),
    "a rate over 100 kHz": (_plain, "200000", "out.csv", "--rate must be from 1 to 100000 Hz"),
    "a negative rate": (_plain, "-30", "out.csv", "--rate must be from 1 to 100000 Hz, got -30"),
    "a NaN rate": (_plain, "nan", "out.csv", "--rate must be from 1 to 100000 Hz, got nan"),
    "an infinite rate": (_plain, "inf", "out.csv", "--rate must be from 1 to 100000 Hz, got inf"),
    "a rate that is no word": (_plain, "fast", "out.csv", "invalid float value: 'fast'"),
    "a ratio out of reach": (_plain, "30.0001", "out.csv", "cannot resample 25 Hz to 30.0001"),
    "the same rate": (_plain, "25", "out.csv", "is already at 25 Hz"),
    "one sample": (
        lambda tmp: _plain(tmp, n=1),
        "30",
        "out.csv",
        "has 1 sample; resampling needs at least 2",
    ),
    "too many new samples": (
        lambda tmp: _plain(tmp, n=4000, rate=30.0),
        "100000",
        "out.csv",
        f"over {MAX_OUTPUT_SAMPLES}",
    ),
    "--out not a .csv": (_plain, "30", "out.txt", "--out must be a .csv file"),
    "--out the input": (_plain, "30", "in.csv", "is the input; not overwritten"),
    "--out the input through ./": (_plain, "30", "./sub/../in.csv", "is the input"),
    "--out sharing the input's sidecar": (
        _plain,
        "30",
        "in.CSV",
        "its sidecar in.json would overwrite the input's sidecar",
    ),
    "--out a manifest's name": (_plain, "30", "manifest.csv", "is the name of a dataset's"),
    "no input": (lambda tmp: tmp / "nope.csv", "30", "out.csv", "no such trajectory file"),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_each_refusal_is_one_line_exit_2_and_writes_nothing(case, tmp_path, capsys):
    make, rate, out, message = REFUSED[case]
    (tmp_path / "sub").mkdir()
    src = make(tmp_path)
    before = _tree(tmp_path)
    argv = ["data", "resample", str(src), "--rate", rate, "--out", str(tmp_path / out)]
    if case == "a rate that is no word":  # argparse's own usage error
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--json"])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0]
    else:
        assert main([*argv, "--json"]) == 2
        line = _one_line_error(capsys)
        assert message in line, line
    assert _tree(tmp_path) == before  # nothing written, no temporary file left


def test_the_gap_message_says_to_fill_or_cut(tmp_path, capsys):
    src = _gappy(tmp_path)
    assert main(_resample(src, 30, tmp_path / "out.csv")) == 2
    line = _one_line_error(capsys)
    assert line.startswith(f"surgpath: error: {src}: ")
    assert "tracker lost the target" in line and "fill them" in line and "cut them" in line
    assert "first at 1.6 s, channel 'x'" in line


def test_the_grid_refusal_is_the_models_rule(tmp_path):
    # the same times are refused here and by surgpath.transfer.rates.check_one_grid
    from surgpath.transfer.rates import check_one_grid

    base = np.arange(60) / 25.0
    cases = {
        "regular": base,
        "jitter within a quarter period": base + 0.2 / 25.0 * (np.arange(60) % 2),
        "one row dropped": np.delete(base, 30),
        "a step of 1.3 periods": np.r_[base[:30], base[30:] + 0.3 / 25.0],
    }
    for name, times in cases.items():
        traj = Trajectory(np.c_[times, times], ("x", "y"), 25.0, times=times)
        try:
            check_one_grid(traj, "x")
            models = True
        except SurgpathInputError:
            models = False
        try:
            resample_trajectory(traj, 30.0)
            ours = True
        except SurgpathInputError:
            ours = False
        assert ours == models, name
    assert not ours  # the last case is refused by both


def test_an_existing_user_file_or_another_trajectory_is_not_replaced(tmp_path, capsys):
    src = _plain(tmp_path)
    notes = tmp_path / "notes.csv"
    notes.write_text("precious\n")
    other = _write(tmp_path / "other.csv", np.zeros((5, 2)), ("x", "y"), 30.0)
    orphan = tmp_path / "lonely.json"  # a sidecar-to-be that is someone's JSON
    orphan.write_text('{"keep": true}\n')
    suggestion = tmp_path / "p.csv"
    write_trajectory(
        Trajectory(np.zeros((5, 2)), ("x", "y"), 30.0),
        suggestion,
        provenance={"kind": "surgpath-suggestion"},
    )
    before = _tree(tmp_path)
    for out, why in (
        (notes, "has no sidecar notes.json to say so"),
        (other, "describes no resampled trajectory"),
        (tmp_path / "lonely.csv", "lonely.json: exists and is not an earlier resampled"),
        (suggestion, "describes a surgpath-suggestion"),
    ):
        assert main(_resample(src, 30, out)) == 2
        line = _one_line_error(capsys)
        assert why in line and "not overwritten" in line, line
    assert _tree(tmp_path) == before


def test_a_link_to_the_input_is_the_input(tmp_path, capsys):
    src = _plain(tmp_path)
    (tmp_path / "soft.csv").symlink_to(src)
    os.link(src, tmp_path / "hard.csv")
    before = _tree(tmp_path)
    for name in ("soft.csv", "hard.csv"):
        assert main(_resample(src, 30, tmp_path / name)) == 2
        assert "is the input" in _one_line_error(capsys)
    assert _tree(tmp_path) == before


def test_a_trial_of_a_data_set_is_not_replaced_but_may_be_read(tmp_path, capsys):
    from surgpath.trajectory import write_dataset

    t = np.arange(90) / 30.0
    trials = [
        Trajectory(np.c_[np.sin(t), t], ("x", "y"), 30.0, meta={"trial_id": i, "label": "expert"})
        for i in ("A", "B")
    ]
    folder = write_dataset(trials, tmp_path / "data")
    before = _tree(folder)
    a, b = folder / "trials" / "A.csv", folder / "trials" / "B.csv"
    assert main(_resample(a, 25, b)) == 2
    assert "is a trial of the dataset" in _one_line_error(capsys)
    assert _tree(folder) == before
    assert main(_resample(a, 25, tmp_path / "A25.csv")) == 0  # reading one is fine
    assert "wrote" in capsys.readouterr().out
    assert _tree(folder) == before


def test_an_earlier_output_is_replaced(tmp_path, capsys):
    src, out = _sine_file(tmp_path), tmp_path / "out.csv"
    assert main(_resample(src, 30, out)) == 0
    assert main(_resample(src, 20, out)) == 0  # the same command, another rate
    capsys.readouterr()
    r = read_trajectory(out)
    assert r.rate == 20.0 and r.n_samples == 200
    assert earlier_resampled(out) == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "in.csv",
        "in.json",
        "out.csv",
        "out.json",
    ]
    # ... and a resampled file may itself be resampled, into another file
    assert main(_resample(out, 30, tmp_path / "again.csv")) == 0
    prov = json.loads((tmp_path / "again.json").read_text())["meta"]["provenance"]
    assert prov["input_provenance"]["kind"] == RESAMPLED_KIND
    assert prov["input_provenance"]["input_provenance"]["video_sha256"] == "ab" * 32


def test_the_output_is_checked_before_the_input_is_read(tmp_path, capsys):
    (tmp_path / "dir.csv").mkdir()
    assert main(_resample(tmp_path / "missing.csv", 30, tmp_path / "dir.csv")) == 2
    assert "is a folder" in _one_line_error(capsys)
    with pytest.raises(SurgpathInputError, match="is the input"):
        check_resample_out(tmp_path / "x.csv", tmp_path / "./x.csv")


def test_the_rate_messages_of_the_transfer_commands_name_this_command():
    from surgpath.transfer.reference import check_same_kind

    t = np.arange(60) / 30.0
    e = Trajectory(np.c_[t, t], ("x", "y"), rate=30.0, meta={"path": "E.csv"})
    n = Trajectory(np.c_[t, t], ("x", "y"), rate=25.0, meta={"path": "N.csv"})
    with pytest.raises(SurgpathInputError) as err:
        check_same_kind(n, e, ("x", "y"))
    assert str(err.value).endswith("resample one of them first (`surgpath data resample`)")


def test_the_readme_lists_the_command():
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert "surgpath data resample " in readme
