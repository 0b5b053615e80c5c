"""Cataract-LMM loader against generated clips whose true tool path (mm) is known."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from surgpath.data.cataract_lmm import (
    CORNEA_DIAMETER_MM,
    DEFAULT_THRESHOLD,
    clip_match_key,
    load_cataract_lmm,
    read_skill_scores,
)
from surgpath.data.fixtures import write_cataract_lmm_release
from surgpath.errors import SurgpathInputError


@pytest.fixture(scope="module")
def release(tmp_path_factory: pytest.TempPathFactory):
    return write_cataract_lmm_release(
        tmp_path_factory.mktemp("cataract"), n_clips=4, seed=1, unscored=[4], orphan_scores=1
    )


def test_layout(release) -> None:
    root = release.root
    assert (root / "4_Instrument_Tracking/annotations/TR_S1_0001_P03/TR_0001_S1_P03.json").is_file()
    assert (root / "4_Instrument_Tracking/annotations/TR_S2_0002_P03/TR_0002_S2_P03.json").is_file()
    header = release.scores_path.read_text().splitlines()[0]
    assert header.startswith("clip_key,instrument_handling,motion,")
    assert clip_match_key("SK_0042_S1_P03") == clip_match_key("TR_0042_S1_P03.json")


def test_tool_path_relative_to_pupil_in_mm(release) -> None:
    res = load_cataract_lmm(release.root)
    assert len(res.trajectories) == 4
    for t in res.trajectories:
        truth = release.truth_mm[t.trial_id]
        gaps = np.isnan(truth[:, 0])
        assert gaps.any() and not gaps.all()
        assert np.array_equal(np.isnan(t.data[:, 0]), gaps)  # invisible / absent = gap
        np.testing.assert_allclose(t.data[~gaps], truth[~gaps], atol=1e-9)
        assert t.channels == ("x", "y") and t.units == "mm" and t.rate == 30.0
        assert t.meta["reference_id"] == "pupil"
        assert t.meta["tool_id"] == "capsulorhexis_forceps"
        assert t.frames[0] == 1 and t.times[0] == pytest.approx(1 / 30, abs=1e-6)
        assert t.meta["gap_fraction"] == pytest.approx(gaps.mean())
        # a capsulorhexis of radius 2.75 +- 0.2 mm around the pupil centre
        r = np.hypot(*t.data[~gaps].T)
        assert r.min() > 2.5 and r.max() < 3.0


def test_labels_by_mean_score_threshold(release) -> None:
    res = load_cataract_lmm(release.root)
    by_id = {t.trial_id: t for t in res.trajectories}
    for stem, scores in release.scores.items():
        mean = sum(scores.values()) / 6
        t = by_id[stem]
        assert t.score == pytest.approx(mean)
        assert t.label == ("expert" if mean >= DEFAULT_THRESHOLD else "novice")
        assert t.label == release.labels[stem]
    assert by_id["TR_0004_S2_P03"].label is None
    # a threshold above every mean makes every scored clip a novice
    high = load_cataract_lmm(release.root, threshold=5.0).trajectories
    assert {t.label for t in high if t.score is not None} == {"novice"}


def test_problems(release) -> None:
    res = load_cataract_lmm(release.root)
    text = "\n".join(res.problems)
    assert "TR_0004_S2_P03.json: no row in skill_scores.csv" in text
    assert "SK_9000_S1_P03 has no tracking JSON" in text


def test_units_scale_and_reference_options(release) -> None:
    mm = load_cataract_lmm(release.root).trajectories[0]
    pupil = load_cataract_lmm(release.root, units="pupil").trajectories[0]
    np.testing.assert_allclose(pupil.data * CORNEA_DIAMETER_MM, mm.data, equal_nan=True)
    assert pupil.units == "pupil"
    # the fixture's cornea box is 1.6 x the pupil box around the same centre
    cornea = load_cataract_lmm(release.root, reference=["cornea"]).trajectories[0]
    both = ~np.isnan(cornea.data[:, 0]) & ~np.isnan(mm.data[:, 0])
    np.testing.assert_allclose(cornea.data[both], mm.data[both] / 1.6, atol=1e-9)
    assert cornea.meta["reference_id"] == "cornea"
    # one scale for the whole clip instead of per frame: wrong by the zoom factor
    fixed = load_cataract_lmm(release.root, per_frame_scale=False).trajectories[0]
    ok = ~np.isnan(mm.data[:, 0])
    ratio = np.hypot(*fixed.data[ok].T) / np.hypot(*mm.data[ok].T)
    assert ratio.max() / ratio.min() > 1.2


def test_tool_choice(tmp_path: Path) -> None:
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=1, second_tool="cystotome")
    res = load_cataract_lmm(fx.root)
    assert res.trajectories[0].meta["tool_id"] == "capsulorhexis_forceps"
    assert any("several tools" in p for p in res.problems)
    other = load_cataract_lmm(fx.root, tool="cystotome").trajectories[0]
    assert other.meta["tool_id"] == "cystotome"
    with pytest.raises(SurgpathInputError, match=r"no tool 'phaco'.*cystotome"):
        load_cataract_lmm(fx.root, tool="phaco")
    with pytest.raises(SurgpathInputError, match=r"no visible reference instrument \['iris'\]"):
        load_cataract_lmm(fx.root, reference=["iris"])


def test_single_json_and_explicit_scores(tmp_path: Path) -> None:
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=2)
    stem = "TR_0002_S2_P03"
    res = load_cataract_lmm(fx.json_paths[stem], scores=fx.scores_path)
    assert [t.trial_id for t in res.trajectories] == [stem]
    assert res.trajectories[0].label == fx.labels[stem]
    assert res.problems == []


def _edit_clip(path: Path, edit) -> None:
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))


def test_malformed_json(tmp_path: Path) -> None:
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=1)
    p = fx.json_paths["TR_0001_S1_P03"]
    good = p.read_text()
    p.write_text(good.replace('"fps"', '"fps" :: ', 1))
    with pytest.raises(SurgpathInputError, match=r"TR_0001_S1_P03\.json, line \d+: invalid JSON"):
        load_cataract_lmm(fx.root)
    p.write_text(good)
    _edit_clip(p, lambda d: d["tracking_data"][3]["instruments"][0].update(bbox=[1, 2, 3]))
    with pytest.raises(SurgpathInputError, match=r"tracking_data\[3\]\.instruments\[0\]\.bbox"):
        load_cataract_lmm(fx.root)
    p.write_text(good)
    _edit_clip(p, lambda d: d["tracking_data"][5].update(frame_index=2))
    with pytest.raises(SurgpathInputError, match="frame_index 2 does not increase"):
        load_cataract_lmm(fx.root)
    p.write_text(good)
    _edit_clip(p, lambda d: d["clip_info"].update(fps=0))
    with pytest.raises(SurgpathInputError, match="fps must be a positive number"):
        load_cataract_lmm(fx.root)


def test_skill_score_errors(tmp_path: Path) -> None:
    p = tmp_path / "skill_scores.csv"
    head = "clip_key,instrument_handling,motion,tissue_handling,microscope_use,"
    head += "commencement_of_flap,circular_completion\n"
    p.write_text(head + "SK_0001_S1_P03,4,4,4,4,4,4\nSK_0002_S1_P03,4,4,x,4,4,4\n")
    with pytest.raises(SurgpathInputError, match=r"line 3: tissue_handling: 'x' is not a number"):
        read_skill_scores(p)
    p.write_text(head + "SK_0001_S1_P03,4,4,4,4,4,7\n")
    with pytest.raises(SurgpathInputError, match=r"line 2: circular_completion: 7.0 is outside"):
        read_skill_scores(p)
    p.write_text("clip_key,motion\nSK_1,3\n")
    with pytest.raises(SurgpathInputError, match=r"line 1: header lacks"):
        read_skill_scores(p)
    p.write_text(head + "SK_0001_S1_P03,4,4,4,4,4,4\nTR_0001_S1_P03,4,4,4,4,4,4\n")
    with pytest.raises(SurgpathInputError, match=r"line 3: clip .* repeated"):
        read_skill_scores(p)


def test_no_clips_is_an_error(tmp_path: Path) -> None:
    (tmp_path / "x.json").write_text('{"other": 1}')
    with pytest.raises(SurgpathInputError, match="no Cataract-LMM tracking JSON"):
        load_cataract_lmm(tmp_path)


# --------------------------------------------------------------- audit findings (one test each)
def test_score_file_not_utf8_is_an_input_error(tmp_path: Path) -> None:
    # Oracle: the loader documents skill_scores.csv as UTF-8 (an optional BOM); bytes that are
    # not UTF-8 are a user's file mistake, so one SurgpathInputError naming the file, never a
    # UnicodeDecodeError traceback.
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=2)
    p = fx.scores_path
    good = p.read_bytes()
    p.write_bytes(good + b"SK_0099_S1_P03_caf\xe9,3,3,3,3,3,3\n")  # one Latin-1 byte, line 4
    with pytest.raises(
        SurgpathInputError, match=r"skill_scores\.csv, line 4: not a UTF-8 text file"
    ):
        read_skill_scores(p)
    p.write_bytes(good.decode().encode("utf-16"))  # saved as UTF-16 (BOM FF FE)
    with pytest.raises(SurgpathInputError, match=r"skill_scores\.csv.*not a UTF-8 text file"):
        load_cataract_lmm(fx.root)
    # a UTF-8 BOM and CRLF endings are still accepted: same rows as the plain file
    p.write_bytes(b"\xef\xbb\xbf" + good.replace(b"\n", b"\r\n"))
    assert set(read_skill_scores(p)) == {"0001_S1_P03", "0002_S2_P03"}


def test_header_only_score_file_is_a_problem(tmp_path: Path) -> None:
    # Oracle: a score file with a header and no rows labels no clip; that must be said once
    # (naming the file), not left as silently unlabelled clips.
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=2)
    fx.scores_path.write_text(fx.scores_path.read_text().splitlines()[0] + "\n")
    res = load_cataract_lmm(fx.root)
    assert [t.label for t in res.trajectories] == [None, None]
    assert len(res.problems) == 1
    assert str(fx.scores_path) in res.problems[0] and "no rows" in res.problems[0]


def test_empty_or_non_utf8_clip_json_is_an_error(tmp_path: Path) -> None:
    # Oracle: read_tracking_json's docstring makes invalid JSON / non-text a SurgpathInputError,
    # and the loader raises for every other malformed clip file (e.g. truncated JSON); an empty
    # or Latin-1 clip file under the tree must do the same, naming the file.
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=2)
    p = fx.json_paths["TR_0002_S2_P03"]
    good = p.read_bytes()
    p.write_text("")
    with pytest.raises(SurgpathInputError, match=r"TR_0002_S2_P03\.json: empty file"):
        load_cataract_lmm(fx.root)
    p.write_bytes(good.replace(b'"P03"', b'"P03\xe9"', 1))
    with pytest.raises(SurgpathInputError, match=r"TR_0002_S2_P03\.json: not a text JSON file"):
        load_cataract_lmm(fx.root)
    # a non-UTF-8 JSON that is no tracking clip at all (no clip keys) is still skipped
    p.write_bytes(good)
    (fx.root / "notes.json").write_bytes(b'{"note": "caf\xe9"}')
    assert len(load_cataract_lmm(fx.root).trajectories) == 2


def test_same_clip_twice_is_an_error(tmp_path: Path) -> None:
    # Oracle: a clip repeated in skill_scores.csv is refused; the same clip's JSON found in two
    # places would give two trials with one id, so it is refused too, naming both files.
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=2)
    copy = fx.root / "TR_0001_S1_P03.json"
    copy.write_bytes(fx.json_paths["TR_0001_S1_P03"].read_bytes())
    with pytest.raises(SurgpathInputError, match=r"clip 0001_S1_P03 found twice") as err:
        load_cataract_lmm(fx.root)
    assert str(copy) in str(err.value) and str(fx.json_paths["TR_0001_S1_P03"]) in str(err.value)


def test_two_score_files_are_refused_unless_one_is_named(tmp_path: Path) -> None:
    # Oracle: with two skill_scores.csv under the root nothing says which holds the labels, so
    # the loader refuses, naming both; the scores argument picks one; problem lines then name
    # the score file's path (not just "skill_scores.csv").
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=2, orphan_scores=1)
    backup = fx.root / "0_backup" / "skill_scores.csv"
    backup.parent.mkdir()
    backup.write_bytes(fx.scores_path.read_bytes())
    with pytest.raises(SurgpathInputError, match=r"2 skill_scores\.csv files") as err:
        load_cataract_lmm(fx.root)
    assert str(backup) in str(err.value) and str(fx.scores_path) in str(err.value)
    res = load_cataract_lmm(fx.root, scores=fx.scores_path)
    assert {t.label for t in res.trajectories} == set(fx.labels.values())
    assert res.problems == [f"{fx.scores_path}, line 4: SK_9000_S1_P03 has no tracking JSON"]


def test_non_finite_coordinates_are_gaps(tmp_path: Path) -> None:
    # Oracle: the module makes a missing detection (absent, visible: false, empty box) a gap,
    # NaN in x and y and counted in gap_fraction; a NaN/Infinity coordinate or box size is no
    # detection either, so frame 4 (tool and pupil visible in the fixture) becomes such a gap.
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=1)
    p = fx.json_paths["TR_0001_S1_P03"]
    truth = fx.truth_mm["TR_0001_S1_P03"]
    assert not np.isnan(truth[4]).any() and not np.isnan(truth[6]).any()
    doc = json.loads(p.read_text())
    insts4 = doc["tracking_data"][4]["instruments"]
    assert insts4[2]["instrument_id"] == "capsulorhexis_forceps"
    insts4[2]["center_point"][0] = float("nan")  # tool x NaN
    insts6 = doc["tracking_data"][6]["instruments"]
    assert insts6[0]["instrument_id"] == "pupil"
    insts6[0]["bbox"][2] = float("inf")  # pupil box width Infinity
    p.write_text(json.dumps(doc))  # writes the NaN / Infinity literals
    t = load_cataract_lmm(fx.root).trajectories[0]
    assert np.isnan(t.data[4]).all() and np.isnan(t.data[6]).all()
    gaps = np.isnan(truth[:, 0])
    gaps[[4, 6]] = True
    assert np.array_equal(np.isnan(t.data).any(axis=1), gaps)
    assert np.array_equal(np.isnan(t.data).all(axis=1), gaps)  # no half-NaN rows
    assert t.meta["gap_fraction"] == pytest.approx(gaps.mean())


def test_overlong_csv_field_is_an_input_error(tmp_path: Path) -> None:
    # Oracle: a cell longer than Python's csv field limit is a malformed score file, so a
    # SurgpathInputError naming the file and the line (3), not a _csv.Error traceback.
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=2)
    lines = fx.scores_path.read_text().splitlines()
    lines[2] = "x" * 200_000 + lines[2]
    fx.scores_path.write_text("\n".join(lines) + "\n")
    with pytest.raises(SurgpathInputError, match=r"skill_scores\.csv, line 3: .*field limit"):
        load_cataract_lmm(fx.root)


def test_infinite_fps_names_the_file(tmp_path: Path) -> None:
    # Oracle: clip_info.fps must be a positive finite number; Infinity is refused by the clip
    # reader with the file's name, like fps 0.
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=1)
    p = fx.json_paths["TR_0001_S1_P03"]
    assert '"fps": 30.0' in p.read_text()
    p.write_text(p.read_text().replace('"fps": 30.0', '"fps": Infinity'))
    with pytest.raises(
        SurgpathInputError,
        match=r"TR_0001_S1_P03\.json: clip_info\.fps must be a positive number, got inf",
    ):
        load_cataract_lmm(fx.root)


def test_names_in_another_case_read_as_the_release_spelling(tmp_path: Path) -> None:
    # Oracle: the same release with the score header and the instrument ids upper-cased gives
    # the same trajectories and labels as the release spelling (lenient about spelling, as
    # the JIGSAWS and CSV loaders are); an id spelt twice in different cases stays ambiguous.
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=2, second_tool="cystotome")
    plain = load_cataract_lmm(fx.root, tool="cystotome")
    head, rest = fx.scores_path.read_text().split("\n", 1)
    fx.scores_path.write_text(head.upper() + "\n" + rest)

    def shout(doc):
        for ent in doc["tracking_data"]:
            for inst in ent["instruments"]:
                inst["instrument_id"] = inst["instrument_id"].upper()

    for p in fx.json_paths.values():
        _edit_clip(p, shout)
    loud = load_cataract_lmm(fx.root, tool="Cystotome")
    assert [t.label for t in loud.trajectories] == [t.label for t in plain.trajectories]
    assert all(t.label is not None for t in loud.trajectories)
    for a, b in zip(loud.trajectories, plain.trajectories, strict=True):
        np.testing.assert_array_equal(a.data, b.data)
        assert a.meta["tool_id"] == "CYSTOTOME"
    # the default tool choice skips the upper-cased reference and anatomy too
    assert load_cataract_lmm(fx.root).trajectories[0].meta["tool_id"] == "CAPSULORHEXIS_FORCEPS"
