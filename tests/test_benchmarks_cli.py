"""The benchmark scripts' command lines: help, argument errors, what they write, labels.

Nothing here runs a benchmark: ``--help`` and bad flags in subprocesses, and the scripts'
small helpers imported directly (their heavy parts replaced by stand-ins).
"""

from __future__ import annotations

import hashlib
import importlib.util
import re
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "benchmarks"
SCRIPTS = sorted(p.name for p in BENCH.glob("bench_*.py"))


def _run(
    args: list[str], cwd: Path, timeout: float = 20.0
) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.perf_counter()
    res = subprocess.run(
        [sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout
    )
    return res, time.perf_counter() - t0


def _load(name: str, monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """Import ``benchmarks/<name>.py`` as a module (its folder on the path, as when run)."""
    monkeypatch.syspath_prepend(str(BENCH))
    spec = importlib.util.spec_from_file_location(f"_bench_{name}", BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_script_is_covered() -> None:
    assert len(SCRIPTS) >= 14


@pytest.mark.parametrize("script", SCRIPTS)
def test_help_prints_the_description_and_runs_nothing(script: str, tmp_path: Path) -> None:
    res, seconds = _run([str(BENCH / script), "--help"], tmp_path)
    assert res.returncode == 0, res.stderr
    assert seconds < 20
    out = res.stdout.lower()
    assert out.startswith("usage:")
    assert "baseline" in out and "target" in out
    assert list(tmp_path.iterdir()) == []  # nothing written where it ran


@pytest.mark.parametrize("script", [*SCRIPTS, "collect_results.py"])
def test_unknown_flag_is_an_argument_error(script: str, tmp_path: Path) -> None:
    res, _ = _run([str(BENCH / script), "--no-such-flag"], tmp_path)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert "unrecognized arguments: --no-such-flag" in res.stderr


@pytest.mark.parametrize(
    ("script", "args"),
    [
        ("bench_transfer_seeds.py", ["--guides", "abc"]),
        ("bench_transfer_seeds.py", ["--config", "x={bad"]),
        ("bench_transfer_quality.py", ["--config", "x={bad"]),
    ],
)
def test_bad_values_are_argument_errors(script: str, args: list[str], tmp_path: Path) -> None:
    res, _ = _run([str(BENCH / script), *args], tmp_path)
    assert res.returncode == 2
    assert "error: argument" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_script_prints_its_machine(script: str) -> None:
    src = (BENCH / script).read_text(encoding="utf-8")
    assert "cpu_model()" in src
    assert re.search(r'print\(\s*f"[^"]*(machine: |CPU: )', src), script


# ---- collect_results.py


def test_collect_check_passes_on_the_committed_tree(tmp_path: Path) -> None:
    res, _ = _run([str(BENCH / "collect_results.py"), "--check"], tmp_path)
    assert res.returncode == 0, res.stderr


def _results_copy(tmp_path: Path) -> Path:
    """A benchmarks folder of two hand-made result files, with collect_results.py in it."""
    b = tmp_path / "b"
    (b / "results").mkdir(parents=True)
    (b / "collect_results.py").write_bytes((BENCH / "collect_results.py").read_bytes())
    (b / "results" / "00_summary.md").write_text("# Summary\n\n| a | b |\n", encoding="utf-8")
    (b / "results" / "x.md").write_text("# X\n\nfigure 1.0 s\n", encoding="utf-8")
    return b


def _md5(p: Path) -> str:
    return hashlib.md5(p.read_bytes()).hexdigest()


def test_collect_check_reports_a_stale_document_and_writes_nothing(tmp_path: Path) -> None:
    b = _results_copy(tmp_path)
    res, _ = _run([str(b / "collect_results.py")], tmp_path)
    assert res.returncode == 0
    doc = b / "RESULTS.md"
    text = doc.read_text(encoding="utf-8")
    # headings demoted one level under the document's title, files in name order
    assert text.index("## Summary") < text.index("## X") and "figure 1.0 s" in text
    res, _ = _run([str(b / "collect_results.py"), "--check"], tmp_path)
    assert res.returncode == 0
    (b / "results" / "x.md").write_text("# X\n\nfigure 2.0 s\n", encoding="utf-8")
    before = _md5(doc)
    res, _ = _run([str(b / "collect_results.py"), "--check"], tmp_path)
    assert res.returncode == 1
    assert "NOT" in res.stderr
    assert _md5(doc) == before  # nothing written
    assert sorted(p.name for p in b.iterdir()) == ["RESULTS.md", "collect_results.py", "results"]


def test_collect_help_writes_nothing(tmp_path: Path) -> None:
    b = _results_copy(tmp_path)
    (b / "RESULTS.md").write_text("stale\n", encoding="utf-8")
    res, _ = _run([str(b / "collect_results.py"), "--help"], tmp_path)
    assert res.returncode == 0 and "--check" in res.stdout
    assert (b / "RESULTS.md").read_text(encoding="utf-8") == "stale\n"


# ---- bench_loaders.py: writes only when asked, and keeps the file's history

OLD_LOADERS = """# Loader benchmark (JIGSAWS kinematics)

Command: `python benchmarks/bench_loaders.py`
Machine: AMD EPYC, 2 cores

| data | MB of text | fields | trials | baseline s | surgpath s | ratio |
|---|---:|---|---:|---:|---:|---:|
| generated 3-task full size | 373.2 | xyz | 120 | 4.895 | 0.885 | 5.53x |

Session 15 notes: the table above is this machine's run.

## Earlier run (Xeon, sessions 1-8)

| generated 3-task full size | 373.2 | xyz | 120 | 1.983 | 0.71 | 2.79x |
"""

ROWS = [
    {
        "data": "generated 3-task full size",
        "tasks": ["Knot_Tying"],
        "megabytes": 1.0,
        "xyz": {"trials": 3, "baseline_s": 0.5, "surgpath_s": 0.25, "speedup": 2.0},
    }
]


def test_loaders_write_keeps_everything_the_file_held(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    mod = _load("bench_loaders", monkeypatch)
    out = tmp_path / "loaders.md"
    out.write_text(OLD_LOADERS, encoding="utf-8")
    mod.write_results(ROWS, "python benchmarks/bench_loaders.py --write", "TestCPU", out=out)
    new = out.read_text(encoding="utf-8")
    lines = new.splitlines()
    assert lines[0] == "# Loader benchmark (JIGSAWS kinematics)"
    assert new.count("# Loader benchmark (JIGSAWS kinematics)") == 1
    # the new run first
    assert new.index("| 0.5 | 0.25 | 2.0x |") < new.index("4.895")
    assert "Machine: TestCPU" in new
    # everything the file held but its title kept verbatim, after the new run
    old_body = "\n".join(OLD_LOADERS.splitlines()[1:]).strip()
    assert old_body in new
    assert new.index(old_body) > new.index("| 0.5 | 0.25 | 2.0x |")
    assert not list(tmp_path.glob("*.tmp"))


def test_loaders_write_into_a_missing_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    mod = _load("bench_loaders", monkeypatch)
    out = tmp_path / "loaders.md"
    mod.write_results(ROWS, "cmd", "TestCPU", out=out)
    new = out.read_text(encoding="utf-8")
    assert "Earlier run" not in new and "| 0.5 | 0.25 | 2.0x |" in new


@pytest.mark.parametrize(("argv", "writes"), [([], False), (["--write"], True)])
def test_loaders_write_only_when_asked(
    argv: list[str], writes: bool, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    mod = _load("bench_loaders", monkeypatch)
    calls = []
    monkeypatch.setattr(mod, "bench", lambda name, root, tasks, repeats: dict(ROWS[0], data=name))
    monkeypatch.setattr(mod, "full_fixture", lambda folder: tmp_path)
    monkeypatch.setattr(mod, "write_results", lambda *a, **k: calls.append(a) or tmp_path / "x")
    monkeypatch.setattr(sys, "argv", ["bench_loaders.py", "--fixture-dir", str(tmp_path), *argv])
    mod.main()
    assert bool(calls) is writes


# ---- bench_transfer_quality.py: no ratio of two zeros; --out


def _fake_result(judge: float, control: float) -> types.SimpleNamespace:
    row = dict.fromkeys(
        (
            "guide_improvement_pct", "judge_improvement_points", "tremor_reduction_pct",
            "back_and_forth_reduction_pct", "sparc_improvement_pct",
            "lowpass_sparc_improvement_pct", "sparc_voluntary_improvement_pct",
            "ldlj_improvement_pct", "deviation_mean_fraction", "deviation_mean_mm",
            "deviation_route_mean_fraction", "seconds",
        ),
        0.0,
    )  # fmt: skip
    row.update(judge_improvement_pct=judge, control_judge_improvement_pct=control)
    return types.SimpleNamespace(summary={"a_ratio_5": row}, tables={"md": "t.md"})


@pytest.mark.parametrize(
    ("judge", "control", "expect"),
    [
        (-0.004, -0.001, "n/a (judge and control gains both ~0)"),
        (13.0, 0.01, "n/a (control gain ~0, judge +13.0 %)"),
        (44.0, -13.3, "judge/control ratio -3.3;"),
        (20.0, 4.0, "judge/control ratio 5.0;"),
    ],
)
def test_transfer_quality_ratio_of_near_zero_gains(
    judge: float, control: float, expect: str, capsys, monkeypatch: pytest.MonkeyPatch
) -> None:
    mod = _load("bench_transfer_quality", monkeypatch)
    mod.show("t", _fake_result(judge, control), (5,))
    out = capsys.readouterr().out
    assert expect in out
    if expect.startswith("n/a"):
        assert not re.search(r"judge/control ratio -?\d", out)


def test_transfer_quality_out_option(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    mod = _load("bench_transfer_quality", monkeypatch)
    assert mod.build_parser().parse_args([]).out == Path("/tmp/surgpath_bench_transfer")
    assert mod.build_parser().parse_args(["--out", str(tmp_path)]).out == tmp_path


# ---- bench_reversal_floor.py: JIGSAWS found from the script's location


def test_reversal_floor_finds_jigsaws_from_any_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    mod = _load("bench_reversal_floor", monkeypatch)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("SURGPATH_JIGSAWS", raising=False)
    got = mod.build_parser().parse_args([]).jigsaws
    assert got == REPO.parent / "shared" / "data" / "jigsaws" and got.is_absolute()
    monkeypatch.setenv("SURGPATH_JIGSAWS", str(tmp_path / "jig"))
    assert mod.build_parser().parse_args([]).jigsaws == tmp_path / "jig"


# ---- bench_gui.py: the tracker label is the configuration's


def test_gui_tracker_label_names_the_configuration(monkeypatch: pytest.MonkeyPatch) -> None:
    from surgpath.tracking.targets import TargetConfig

    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")  # the script sets it; restored after
    mod = _load("bench_gui", monkeypatch)
    label = mod.tracker_label(
        {"pupil": TargetConfig("pupil", reflections=False), "tool": TargetConfig("csrt", True)}
    )
    assert label == "pupil: pupil; tool: csrt + reflection removal"
    assert "pupil+reflections, csrt" not in (BENCH / "bench_gui.py").read_text(encoding="utf-8")
