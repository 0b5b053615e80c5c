"""Audit s19: ``stream`` option bounds, its two output files, an overflow without warnings.

Oracles: the bytes of the files the tests put in ``--out``'s place (they must survive a
refusal), the messages file and summary of a real earlier run (which may be replaced), and
the values the tests give (a negative seed or client count, a haptic rate of 1e308).
"""

from __future__ import annotations

import json
import shutil
import warnings

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.feedback.sinks import MemorySink
from surgpath.feedback.sources import ReplaySource
from surgpath.feedback.stream import StreamConfig, SuggestionEngine, run_stream
from surgpath.trajectory import Trajectory


def _base(files) -> list[str]:
    return [
        "stream",
        str(files["model"]),
        "--expert",
        str(files["expert"]),
        "--novice",
        str(files["novice"]),
        "--steps",
        "1",
        "--span",
        "64",
        "--hop",
        "32",
    ]


def _one_line_error(capsys, *words: str) -> str:
    _, err = capsys.readouterr()
    assert err.startswith("surgpath: error: ") and err.count("\n") == 1, err
    for w in words:
        assert w in err, err
    return err


# --------------------------------------------------------------------------- options
@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--seed", "-1"], ("--seed", "-1")),
        (["--tcp", "0", "--wait-clients", "-1"], ("--wait-clients", "-1")),
        (["--wait-clients", "-1"], ("--wait-clients", "-1")),
        (["--haptic-rate", "1e308"], ("haptic rate", "1e+308")),
        (["--haptic-rate", "1e6"], ("haptic rate", "1e+06")),
        (["--ratio", "1e308"], ("--ratio must be", "from 0 to 1e+06", "1e+308")),
    ],
)
def test_an_option_out_of_range_is_one_line(stream_files, capsys, extra, words) -> None:
    assert main([*_base(stream_files), *extra, "--max-seconds", "5"]) == 2
    _one_line_error(capsys, *words)


def test_the_haptic_rate_bound_is_the_configs() -> None:
    assert StreamConfig(haptic_rate=100_000.0).haptic_rate == 100_000.0
    with pytest.raises(SurgpathInputError, match="haptic rate"):
        StreamConfig(haptic_rate=100_001.0)


def test_waiting_for_a_negative_number_of_clients_is_refused() -> None:
    from surgpath.feedback.sinks import TcpServerSink

    server = TcpServerSink("127.0.0.1", 0)
    try:
        with pytest.raises(SurgpathInputError, match="negative"):
            server.wait_for_clients(-1, timeout=0.1)
    finally:
        server.close()


# ------------------------------------------------------------------------ the outputs
def _snapshot(folder) -> dict[str, bytes | str]:
    return {
        p.name: (str(p.readlink()) if p.is_symlink() else p.read_bytes())
        for p in sorted(folder.iterdir())
    }


def _refused(stream_files, tmp_path, capsys, out, *words: str) -> None:
    before = _snapshot(tmp_path)
    assert main([*_base(stream_files), "--out", str(out)]) == 2
    _one_line_error(capsys, *words)
    assert _snapshot(tmp_path) == before


def test_a_users_file_is_not_replaced(stream_files, tmp_path, capsys) -> None:
    out = tmp_path / "notes.jsonl"
    out.write_text("precious user notes\n")
    _refused(stream_files, tmp_path, capsys, out, str(out), "not an earlier stream log")


def test_a_summary_place_taken_by_a_users_file_is_not_replaced(stream_files, tmp_path, capsys):
    out = tmp_path / "run.jsonl"
    (tmp_path / "run.json").write_text('{"my": "settings"}\n')
    _refused(stream_files, tmp_path, capsys, out, "run.json", "not an earlier stream summary")


def test_a_trajectory_and_its_sidecar_are_not_replaced(stream_files, tmp_path, capsys) -> None:
    shutil.copy(stream_files["novice"], tmp_path / "t.jsonl")  # a CSV under a .jsonl name
    shutil.copy(stream_files["novice"].with_suffix(".json"), tmp_path / "t.json")
    _refused(stream_files, tmp_path, capsys, tmp_path / "t.jsonl", "t.jsonl")
    (tmp_path / "t.jsonl").unlink()  # the summary's place alone: a trajectory's sidecar
    _refused(stream_files, tmp_path, capsys, tmp_path / "t.jsonl", "t.json", "format")


def test_the_summary_may_not_be_the_novices_sidecar(stream_files, tmp_path, capsys) -> None:
    novice = tmp_path / "N.csv"
    shutil.copy(stream_files["novice"], novice)
    shutil.copy(stream_files["novice"].with_suffix(".json"), tmp_path / "N.json")
    before = _snapshot(tmp_path)
    argv = [*_base(stream_files), "--out", str(tmp_path / "N.jsonl")]
    argv[argv.index("--novice") + 1] = str(novice)
    assert main(argv) == 2
    _one_line_error(capsys, "N.json", "sidecar of the novice trajectory")
    assert _snapshot(tmp_path) == before


def test_a_link_to_a_copy_of_an_input_is_not_replaced(stream_files, tmp_path, capsys) -> None:
    copy = tmp_path / "copyin"
    shutil.copy(stream_files["novice"], copy)
    link = tmp_path / "link.jsonl"
    link.symlink_to(copy)
    _refused(stream_files, tmp_path, capsys, link, "link.jsonl")


@pytest.mark.parametrize(
    "text", ["[" * 100000 + "]" * 100000, '{"v": ' + "9" * 5000 + "}"], ids=["deep", "hugeint"]
)
def test_a_log_of_deep_or_huge_json_is_not_an_earlier_log(tmp_path, text) -> None:
    from surgpath.feedback.sinks import earlier_stream_log, earlier_stream_summary

    p = tmp_path / "x.jsonl"
    p.write_text(text + "\n")
    assert earlier_stream_log(p)  # refused in words, no traceback
    s = tmp_path / "x.json"
    s.write_text(text)
    assert earlier_stream_summary(s)


def test_an_empty_out_name_is_refused(stream_files, tmp_path, capsys) -> None:
    assert main([*_base(stream_files), "--out", ""]) == 2
    _one_line_error(capsys, "--out")


def test_an_earlier_stream_is_replaced(stream_files, tmp_path, capsys) -> None:
    from surgpath.feedback.sinks import check_stream_outputs

    out = tmp_path / "run.jsonl"
    argv = [*_base(stream_files), "--out", str(out), "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["format"] == "surgpath-stream-summary"
    assert json.loads(out.with_suffix(".json").read_text())["format"] == first["format"]
    lines = out.read_text().splitlines()
    assert json.loads(lines[0])["kind"] == "sample"
    assert check_stream_outputs(out) == (out, out.with_suffix(".json"))
    assert main(argv) == 0  # the same command again
    assert len(out.read_text().splitlines()) == len(lines)


def test_a_summary_from_before_the_format_is_an_earlier_summary(tmp_path) -> None:
    from surgpath.feedback.sinks import earlier_stream_summary

    old = {k: 0 for k in ("samples", "messages", "stop_reason", "latency_ms", "sinks")}
    p = tmp_path / "run.json"
    p.write_text(json.dumps({**old, "parameters": {}}))
    assert earlier_stream_summary(p) == ""
    p.write_text(json.dumps(old))  # not all of a summary's keys
    assert earlier_stream_summary(p)


# ----------------------------------------------------------------------- the overflow
def test_an_overflowing_sample_is_refused_naming_the_file_without_warnings(
    make_constructor, stream_parts
):
    guide, _, novice, _ = stream_parts
    data = novice.select(guide.channels).data.copy()
    data[40, 0] = 1e308  # finite; its velocity is not
    bad = Trajectory(data, guide.channels, rate=novice.rate, meta={"path": "N_bad.csv"})
    engine = SuggestionEngine(make_constructor(), mode="inline")
    cfg = StreamConfig(haptic_rate=120.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning would fail the test
        with pytest.raises(SurgpathInputError) as err:
            run_stream(ReplaySource(bad, guide.channels), engine, [MemorySink()], 30.0, "mm", cfg)
    text = str(err.value)
    assert text.startswith("N_bad.csv: sample 40 ") and "\n" not in text
    assert np.isfinite(data[:40]).all()
