"""Loader benchmark: JIGSAWS kinematics parsing, surgpath vs a plain ``np.loadtxt`` per file.

Run: ``python benchmarks/bench_loaders.py [--fixture-dir DIR] [--repeats N] [--write]``

Two data sets:

- the real JIGSAWS knot tying (``../shared/data/jigsaws``, or ``$SURGPATH_JIGSAWS``), if
  present;
- a generated full-size three-task release in the same layout (Knot_Tying, Needle_Passing,
  Suturing; subjects B..I, 5 trials each, random-walk kinematics of realistic length, about
  380 MB of text), written once to ``--fixture-dir`` and reused.

Baseline (named in the output): ``np.loadtxt(file)`` on every file (numpy's C parser, all
76 columns, which also checks that every row has 76 fields), then selecting the columns.
surgpath: :func:`surgpath.data.jigsaws.load_jigsaws` (labels and meta included), default
arms and fields (both slave tool tips, xyz). Both give identical arrays (checked). The best
of ``--repeats`` runs is reported (the machine is shared, so timings are noisy).

Target (issue 2): all three tasks (xyz) loaded in under 5 s; ratio printed against the
baseline.

Nothing is written unless ``--write`` is given. With ``--write`` the new run goes to the top
of ``benchmarks/results/loaders.md`` (beside this script, whatever the working folder) and
everything the file held before is kept below it, under an "Earlier run" heading: notes and
the runs of other machines are never deleted.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from _machine import cpu_model  # noqa: E402
from surgpath.data.fixtures import write_jigsaws_release  # noqa: E402
from surgpath.data.jigsaws import TASKS, kinematic_columns, load_jigsaws  # noqa: E402

FULL_SPEC = {"tasks": list(TASKS), "subjects": "BCDEFGHI", "length": [1000, 4300], "seed": 7}


def baseline(root: Path, tasks: list[str], cols: np.ndarray) -> dict[str, np.ndarray]:
    """Plain ``np.loadtxt`` per non-empty kinematics file, then column selection."""
    out = {}
    for task in tasks:
        for p in sorted((root / task / "kinematics" / "AllGestures").glob("*.txt")):
            if p.stat().st_size == 0:
                continue
            a = np.loadtxt(p, ndmin=2)
            if a.shape[1] != 76:
                raise ValueError(f"{p}: {a.shape[1]} columns")
            out[p.stem] = a[:, cols]
    return out


def best_of(fn, repeats: int) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def text_megabytes(root: Path, tasks: list[str]) -> float:
    n = sum(
        p.stat().st_size
        for t in tasks
        for p in (root / t / "kinematics" / "AllGestures").glob("*.txt")
    )
    return n / 1e6


def full_fixture(folder: Path) -> Path:
    """The generated full-size release, written once (keyed by its spec)."""
    stamp = folder / "spec.json"
    if stamp.is_file() and json.loads(stamp.read_text()) == FULL_SPEC:
        return folder / "release"
    print(f"writing the full-size fixture to {folder} (once) ...", flush=True)
    t0 = time.perf_counter()
    write_jigsaws_release(
        folder / "release",
        tasks=FULL_SPEC["tasks"],
        subjects=FULL_SPEC["subjects"],
        length=tuple(FULL_SPEC["length"]),
        seed=FULL_SPEC["seed"],
        keep_values=False,
    )
    stamp.write_text(json.dumps(FULL_SPEC))
    print(f"  written in {time.perf_counter() - t0:.1f} s", flush=True)
    return folder / "release"


def bench(name: str, root: Path, tasks: list[str], repeats: int) -> dict[str, object]:
    """Time baseline and surgpath on one release; check identical results."""
    mb = text_megabytes(root, tasks)
    row: dict[str, object] = {"data": name, "tasks": tasks, "megabytes": round(mb, 1)}
    for fields in (["xyz"], ["xyz", "rotation", "linear_velocity", "rotational_velocity"]):
        cols, _ = kinematic_columns(["slave_left", "slave_right"], fields)
        t_base, ref = best_of(lambda c=cols: baseline(root, tasks, c), repeats)
        t_ours, res = best_of(lambda f=fields: load_jigsaws(root, tasks=tasks, fields=f), repeats)
        got = {t.trial_id: t.data for t in res.trajectories}
        assert got.keys() == ref.keys(), "different trials loaded"
        assert all(np.array_equal(got[k], ref[k]) for k in ref), "different values"
        key = "+".join(fields) if len(fields) == 1 else f"{len(cols)} columns"
        row[key] = {
            "trials": len(got),
            "baseline_s": round(t_base, 3),
            "surgpath_s": round(t_ours, 3),
            "speedup": round(t_base / t_ours, 2),
            "surgpath_MB_per_s": round(mb / t_ours, 1),
        }
        print(
            f"{name:<28} {key:<12} {len(got):>4} trials {mb:7.1f} MB | "
            f"baseline np.loadtxt {t_base:6.3f} s | surgpath {t_ours:6.3f} s | "
            f"ratio {t_base / t_ours:5.2f}x",
            flush=True,
        )
    return row


RESULTS_FILE = REPO / "benchmarks" / "results" / "loaders.md"
TITLE = "# Loader benchmark (JIGSAWS kinematics)"


def merged_results(new_section: str, old: str, cpu: str) -> str:
    """The results file with ``new_section`` on top and all of ``old`` kept below it.

    Parameters
    ----------
    new_section : str
        The latest run (its lines after the title).
    old : str
        What the file held (empty if none); its title line is dropped, every other line kept.
    cpu : str
        The machine of the new run (named in the heading above the kept text).

    Returns
    -------
    str
        ``TITLE``, the new run, then an "Earlier run" heading over the previous content.
    """
    old_lines = old.strip("\n").splitlines()
    if old_lines and old_lines[0].strip() == TITLE:
        old_lines = old_lines[1:]
    kept = "\n".join(old_lines).strip("\n")
    text = f"{TITLE}\n\n{new_section.strip()}\n"
    if kept:
        stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
        text += f"\n## Earlier run (the latest section before the {cpu} run of {stamp})\n\n{kept}\n"
    return text


def write_results(
    rows: list[dict[str, object]], cmd: str, cpu: str, out: Path = RESULTS_FILE
) -> Path:
    """Put the new run on top of ``out``, keeping everything the file held (atomic write)."""
    from surgpath.io_utils import atomic_write_text

    lines = [
        f"Command: `{cmd}`  ",
        f"Machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}; load average during the run "
        f"{os.getloadavg()[0]:.1f} (other jobs were running)  ",
        "Baseline: `np.loadtxt` per file (C parser, all 76 columns, checks 76 fields a row), "
        "then column selection. surgpath: `load_jigsaws` (labels and meta included). "
        "Identical arrays checked. Best of the repeats; the machine is shared, timings noisy.",
        "",
        "| data | MB of text | fields | trials | baseline s | surgpath s | ratio |",
        "|---|---:|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        for key, v in r.items():
            if isinstance(v, dict):
                lines.append(
                    f"| {r['data']} | {r['megabytes']} | {key} | {v['trials']} | "
                    f"{v['baseline_s']} | {v['surgpath_s']} | {v['speedup']}x |"
                )
    old = out.read_text(encoding="utf-8") if out.is_file() else ""
    atomic_write_text(out, merged_results("\n".join(lines), old, cpu))
    return out


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows the whole docstring)."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--fixture-dir",
        type=Path,
        default=Path(os.environ.get("TMPDIR", "/tmp")) / "surgpath_bench_jigsaws_full",
        help="where the generated full-size release is written once and reused "
        "(default $TMPDIR/surgpath_bench_jigsaws_full)",
    )
    ap.add_argument("--repeats", type=int, default=3, help="timed runs, best kept (default 3)")
    w = ap.add_mutually_exclusive_group()
    w.add_argument(
        "--write",
        action="store_true",
        help="put this run on top of benchmarks/results/loaders.md, keeping what it holds",
    )
    w.add_argument("--no-write", action="store_true", help="write nothing (the default)")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the figures; with ``--write`` add them to the results file."""
    args = build_parser().parse_args(argv)
    cpu = cpu_model()
    print(
        f"machine: {cpu}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}",
        flush=True,
    )
    rows = []
    real = Path(os.environ.get("SURGPATH_JIGSAWS", REPO.parent / "shared" / "data" / "jigsaws"))
    if (real / "Knot_Tying" / "kinematics" / "AllGestures").is_dir():
        rows.append(bench("real JIGSAWS knot tying", real, ["Knot_Tying"], args.repeats))
    else:
        print(f"real JIGSAWS not found at {real}: skipped", flush=True)
    full = full_fixture(args.fixture_dir)
    rows.append(bench("generated 3-task full size", full, list(TASKS), args.repeats))
    full_s = rows[-1]["xyz"]["surgpath_s"]  # type: ignore[index]
    print(f"all three tasks (xyz): {full_s:.2f} s (target < 5 s)", flush=True)
    if args.write:
        cmd = "python benchmarks/bench_loaders.py --write" + (
            f" --repeats {args.repeats}" if args.repeats != 3 else ""
        )
        print(f"wrote {write_results(rows, cmd, cpu)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
