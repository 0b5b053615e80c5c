"""A trainee path at another rate than the guide's: what the resampling keeps, what it cannot.

A PAL microscope video gives the trainee's path at 25 fps; the demo's models are trained at
30 Hz. ``surgpath suggest`` resamples the path to the guide's rate, constructs there and
brings the change back (:mod:`surgpath.transfer.rates`). This benchmark measures, on a demo
folder's models (``surgpath demo`` output; ``--demo DIR``, or a full demo run into a
temporary folder when it is left out, about 4 minutes):

1. the resampler (:func:`surgpath.polyphase.resample`) against scipy's default polyphase
   filter (the named baseline: ``resample_poly`` with its default window and length): the
   gain a 12 Hz sine keeps from 25 to 30 Hz, the share of a 13 Hz sine that aliases from
   30 to 25 Hz, and the ripple an offset of 300 (a position in pixels) gets at 25 -> 30 Hz;
2. the suggestion at b/a 5 (default construction) for the demo's novice (``--novice``,
   against ``--expert``), judged by the demo's position and velocity judges, in four
   versions of the same motion: as recorded at 30 Hz (the baseline of the ratios),
   resampled to 25 Hz (what a 25 fps video gives), low-passed at 12.5 Hz at 30 Hz (the
   band a 25 Hz recording lacks, taken out without resampling), and with 1e-4 mm of white
   noise at 30 Hz (three seeds: how much any small change moves the figure).

No issue sets a target for these figures. The resampler's own targets (set when its filter
was lengthened): keep >= 99 % of a 12 Hz sine from 25 to 30 Hz, let < 1 % of a 13 Hz sine
alias from 30 to 25 Hz, keep a line exactly. The suggestions are measured, not targeted.

Run: ``python benchmarks/bench_transfer_rates.py --demo surgpath-demo`` (results in
``benchmarks/results/transfer.md``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.signal import butter, resample_poly, sosfiltfilt

from _machine import cpu_model
from surgpath.metrics.tremor import tremor_power_ratio
from surgpath.polyphase import resample
from surgpath.skill.store import load_model
from surgpath.trajectory import Trajectory, read_trajectory
from surgpath.transfer.judge import load_judge, score
from surgpath.transfer.suggest import suggest


def _sine_gain(fn, f: float, rate: float, target: float) -> float:
    """RMS of a resampled unit sine of ``f`` Hz over that of the sine at the new times."""
    t = np.arange(int(100 * rate)) / rate
    y = fn(np.sin(2 * np.pi * f * t)[:, None], rate, target)
    ty = np.arange(len(y)) / target
    mid = slice(len(y) // 5, -len(y) // 5)
    if f < target / 2:
        return float(np.std(y[mid]) / np.std(np.sin(2 * np.pi * f * ty[mid])))
    return float(np.std(y[mid]) / np.std(np.sin(2 * np.pi * f * t)))  # what aliased


def _scipy_default(x: np.ndarray, rate: float, target: float) -> np.ndarray:
    from surgpath.polyphase import resample_factors

    up, down = resample_factors(rate, target)
    return resample_poly(x, up, down, axis=0, padtype="line")


def resampler_table() -> list[str]:
    """The resampler's figures against scipy's default filter."""
    rows = [
        "| figure | scipy default (baseline) | surgpath.polyphase | ratio |",
        "|---|---|---|---|",
    ]
    cases = [
        ("12 Hz sine kept, 25 -> 30 Hz", 12.0, 25.0, 30.0),
        ("11 Hz sine kept, 25 -> 30 Hz", 11.0, 25.0, 30.0),
        ("13 Hz sine aliased, 30 -> 25 Hz", 13.0, 30.0, 25.0),
        ("14 Hz sine aliased, 30 -> 25 Hz", 14.0, 30.0, 25.0),
    ]
    for name, f, r, tg in cases:
        a, b = _sine_gain(_scipy_default, f, r, tg), _sine_gain(resample, f, r, tg)
        rows.append(f"| {name} | {a:.4f} | {b:.4f} | {b / a:.2f}x |")
    t = np.arange(2500) / 25.0
    x = np.c_[300 + 0 * t, 300 + 0.5 * t]  # an offset (a position in pixels) and a line
    errs = []
    for fn in (_scipy_default, resample):
        y = fn(x, 25.0, 30.0)
        ty = np.arange(len(y)) / 30.0
        errs.append(float(np.abs(y - np.c_[300 + 0 * ty, 300 + 0.5 * ty])[300:-300].max()))
    rows.append(
        f"| offset 300 and a line, largest error 25 -> 30 Hz | {errs[0]:.3g} | {errs[1]:.3g} "
        f"| {errs[1] / errs[0]:.1e}x |"
    )
    return rows


def _with(traj: Trajectory, data: np.ndarray, rate: float) -> Trajectory:
    return Trajectory(data, traj.channels, rate, units=traj.units, meta=dict(traj.meta))


def suggestion_table(demo: Path, novice_id: str, expert_id: str) -> list[str]:
    """The suggestion at b/a 5 for four versions of the same novice motion."""
    guide = load_model(demo / "guide")
    judges = {
        "position": load_judge(demo / "judge"),
        "velocity": load_judge(demo / "judge_velocity"),
    }
    novice = read_trajectory(demo / "data" / "trials" / f"{novice_id}.csv")
    expert = read_trajectory(demo / "data" / "trials" / f"{expert_id}.csv")
    assert novice.rate == 30.0, novice.rate
    sos = butter(8, 12.5, fs=30.0, output="sos")
    rng = np.random.default_rng(0)
    versions = [
        ("as recorded, 30 Hz (baseline)", novice),
        ("resampled to 25 Hz", _with(novice, resample(novice.data, 30.0, 25.0), 25.0)),
        (
            "low-passed at 12.5 Hz, 30 Hz",
            _with(novice, sosfiltfilt(sos, novice.data, axis=0), 30.0),
        ),
    ]
    for k in range(3):
        noisy = novice.data + 1e-4 * rng.standard_normal(novice.data.shape)
        versions.append((f"+ 1e-4 mm noise #{k}, 30 Hz", _with(novice, noisy, 30.0)))
    rows = [
        "| novice | position judge | velocity judge | tremor ratio before -> after | seconds |"
        " ratio to baseline (position) |",
        "|---|---|---|---|---|---|",
    ]
    print("\n".join(rows), flush=True)
    base = None
    for name, n in versions:
        t0 = time.perf_counter()
        p = suggest(guide, n, expert, 5.0).path
        sec = time.perf_counter() - t0
        gains = {k: 100 * (score(j, p) / score(j, n) - 1) for k, j in judges.items()}
        base = gains["position"] if base is None else base
        trem = (tremor_power_ratio(n.data, n.rate), tremor_power_ratio(p.data, p.rate))
        rows.append(
            f"| {name} | {gains['position']:+.1f} % | {gains['velocity']:+.1f} % | "
            f"{trem[0]:.3g} -> {trem[1]:.3g} | {sec:.1f} | {gains['position'] / base:.2f} |"
        )
        print(rows[-1], flush=True)
    return rows


def main(argv: list[str] | None = None) -> None:
    """Print both tables (Markdown), with the machine."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--demo", type=Path, help="a `surgpath demo` output folder (default: run one)")
    ap.add_argument("--novice", default="S04_T01", help="the demo data's novice trial (S04_T01)")
    ap.add_argument("--expert", default="S06_T01", help="the expert trial (S06_T01)")
    args = ap.parse_args(argv)
    import os

    import torch

    print(f"machine: {cpu_model()}, {os.cpu_count()} cores, torch {torch.__version__}")
    print("\n".join(resampler_table()), flush=True)
    demo = args.demo
    tmp = None
    if demo is None:
        from surgpath.demo import DemoConfig, run_demo

        tmp = tempfile.TemporaryDirectory()
        print("running the demo (a few minutes)...", file=sys.stderr, flush=True)
        demo = Path(run_demo(Path(tmp.name) / "demo", DemoConfig()).out_dir)
    print()
    suggestion_table(demo, args.novice, args.expert)
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
