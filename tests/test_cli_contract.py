"""The command-line contract of DESIGN.md §6, command by command.

- every command of §6 that the parser has: ``--help`` exits 0 and shows an example;
- a representative bad input (for the commands whose owners are done: data summary/export,
  metrics, synth trajectories, synth video, stream): exit code 2, exactly one line on stderr,
  no traceback, nothing on stdout even with ``--json``, and nothing written;
- ``--json`` of data summary and metrics: one JSON object with at least the §6 keys.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import build_parser, main
from surgpath.data.fixtures import write_jigsaws_release
from surgpath.trajectory import Trajectory, write_trajectory

# DESIGN.md §6 (+ stream, export-onnx and reference, which the parser has too)
DESIGN_COMMANDS = (
    ("demo",),
    ("synth", "trajectories"),
    ("synth", "video"),
    ("data", "summary"),
    ("data", "export"),
    ("metrics",),
    ("train",),
    ("assess",),
    ("export-onnx",),
    ("suggest",),
    ("evaluate",),
    ("stream",),
    ("reference",),
    ("track",),
    ("track-eval",),
    ("gui",),
)

SUMMARY_KEYS = {"trials", "by_label", "by_task", "by_subject", "problems"}
# the §6 list itself (an oracle independent of surgpath.metrics.INDICATOR_KEYS)
METRICS_KEYS = set(
    "sparc ldlj path_length submovements idle_fraction tremor_power_ratio speed_energy "
    "spectral_smoothness sample_entropy spectral_entropy back_and_forth".split()
)


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _available() -> list[tuple[str, ...]]:
    top = _subparsers(build_parser())
    have = []
    for cmd in DESIGN_COMMANDS:
        if cmd[0] in top and (len(cmd) == 1 or cmd[1] in _subparsers(top[cmd[0]])):
            have.append(cmd)
    return have


AVAILABLE = _available()


def test_the_core_commands_are_there() -> None:
    # the families whose owners are done must be in the parser
    for cmd in (
        ("synth", "trajectories"),
        ("synth", "video"),
        ("data", "summary"),
        ("data", "export"),
        ("metrics",),
        ("stream",),
    ):
        assert cmd in AVAILABLE


@pytest.mark.parametrize("cmd", AVAILABLE, ids=" ".join)
def test_help_exits_0_and_teaches_with_an_example(
    cmd: tuple[str, ...], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*cmd, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "example" in out.lower()
    # the examples are real invocations of this very command
    assert f"surgpath {' '.join(cmd)} " in out


def _jigsaws_with_a_75_field_row(tmp: Path) -> Path:
    fx = write_jigsaws_release(tmp / "jig", tasks=("Knot_Tying",), subjects="BC", trials=(1,))
    kin = fx.root / "Knot_Tying" / "kinematics" / "AllGestures" / "Knot_Tying_C001.txt"
    lines = kin.read_text().splitlines()
    lines[4] = " ".join(lines[4].split()[:75])
    kin.write_text("\n".join(lines) + "\n")
    return fx.root


def _csv_with_text_in_a_number(tmp: Path) -> Path:
    t = np.arange(60) / 30.0
    traj = Trajectory(np.column_stack([np.cos(t), np.sin(t)]), ("x", "y"), rate=30.0)
    path = write_trajectory(traj, tmp / "t.csv")
    lines = path.read_text().splitlines()
    cells = lines[7].split(",")
    cells[2] = "abc"
    lines[7] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    return path


# each case: (argv builder from tmp_path, text the one error line holds, paths not to exist)
BadCase = tuple[Callable[[Path], list[str]], str, tuple[str, ...]]
BAD_INPUTS: dict[str, BadCase] = {
    "data summary: missing folder": (
        lambda tmp: ["data", "summary", str(tmp / "nope"), "--json"],
        "no such file or folder",
        (),
    ),
    "data export: a 75-field JIGSAWS row": (
        lambda tmp: [
            "data",
            "export",
            str(_jigsaws_with_a_75_field_row(tmp)),
            "--trial",
            "Knot_Tying_C001",
            "--out",
            str(tmp / "out" / "c001.csv"),
            "--json",
        ],
        "line 5: 75 fields, expected 76",
        ("out",),
    ),
    "metrics: text in a number field": (
        lambda tmp: ["metrics", str(_csv_with_text_in_a_number(tmp)), "--json"],
        "line 8: column 'x': 'abc' is not a number",
        (),
    ),
    "synth trajectories: no trials": (
        lambda tmp: ["synth", "trajectories", str(tmp / "syn"), "--n", "0", "--json"],
        "at least one trial",
        ("syn",),
    ),
    "synth video: not a video name": (
        lambda tmp: ["synth", "video", str(tmp / "v.avi"), "--seconds", "0.2", "--json"],
        "must end in",
        ("v.avi", "v.truth.csv", "v.json"),
    ),
    "stream: missing model folder": (
        lambda tmp: [
            "stream",
            str(tmp / "no_model"),
            "--expert",
            str(tmp / "e.csv"),
            "--novice",
            str(tmp / "n.csv"),
            "--out",
            str(tmp / "s.jsonl"),
            "--json",
        ],
        "no such model folder",
        ("s.jsonl", "s.json"),
    ),
    "data summary: wrong --format": (
        lambda tmp: ["data", "summary", str(tmp), "--format", "xyz", "--json"],
        "unknown format 'xyz'",
        (),
    ),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_exits_2_with_one_line_and_writes_nothing(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv_of, message, not_written = BAD_INPUTS[case]
    argv = argv_of(tmp_path)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # not even with --json
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("surgpath: error: ") and message in lines[0]
    assert "Traceback" not in captured.err
    for name in not_written:
        assert not (tmp_path / name).exists()
    # no temporary or partial file left anywhere
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before


def test_data_summary_json_has_the_design_keys(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fx = write_jigsaws_release(
        tmp_path / "jig",
        tasks=("Knot_Tying",),
        subjects="BC",
        trials=(1, 2),
        empty=["Knot_Tying_C002"],
    )
    assert main(["data", "summary", str(fx.root), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)  # exactly one object on stdout
    assert SUMMARY_KEYS <= set(out)
    assert out["trials"] == 3 and sum(out["by_subject"].values()) == 3
    assert sum(out["by_label"].values()) == sum(out["by_task"].values()) == 3
    assert any("C002" in p for p in out["problems"])


def test_metrics_json_has_the_design_keys(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t = np.arange(0, 10, 1 / 30.0)
    radius = 2.75
    xy = radius * np.column_stack([np.cos(2 * np.pi * t / 10), np.sin(2 * np.pi * t / 10)])
    path = write_trajectory(Trajectory(xy, ("x", "y"), rate=30.0), tmp_path / "circle.csv")
    assert main(["metrics", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert METRICS_KEYS <= set(out)
    # one full turn (the last sample stops 1/300 of a turn short of the start)
    assert out["path_length"] == pytest.approx(2 * np.pi * radius * (1 - 1 / 300), rel=1e-3)


@pytest.mark.parametrize(
    "argv",
    [
        ["synth", "trajectories", "out", "--n", "abc"],
        ["data", "summary", "x", "--units", "foo"],
        ["no-such-command"],
        ["metrics"],
    ],
)
def test_usage_errors_are_one_line_exit_2(argv, capsys):
    from surgpath.cli import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error:" in err[0]


def test_experiment_lines_show_every_judge_and_the_controls():
    from surgpath.cli.common import experiment_lines

    row = {
        "guide_improvement_pct": 16.5,
        "judge_improvement_pct": 44.0,
        "control_judge_improvement_pct": -13.3,
        "lowpass_judge_improvement_pct": 39.9,
        "judge_velocity_improvement_pct": 189.7,
        "judge_velocity_lowpass_improvement_pct": 131.0,
        "tremor_reduction_pct": 77.4,
        "back_and_forth_reduction_pct": -7.7,
        "deviation_mean_fraction": 0.0027,
    }
    summary = {
        "a_ratio_5": row,
        "judges": {"judge": {}, "judge_velocity": {}},
        "n_rows": 3,  # not an experiment: skipped
    }
    (line,) = experiment_lines(summary, scale="the pupil")
    assert line == (
        "  a_ratio_5       guide  +16.5 %  judge  +44.0 % (control -13.3, low-pass +39.9)  "
        "judge_velocity +189.7 % (low-pass +131.0)  tremor -77 %  back-and-forth +8 %  "
        "deviation 0.27 % of the pupil"
    )
