"""Benchmark: every motion indicator on a 10-minute, 30 Hz trial (18000 samples x 2 channels).

Run as ``python benchmarks/bench_metrics.py``. The trial is synthetic capsulorhexis motion
(``surgpath.data.synthetic.generate_trial`` trials of mixed skill, chained end to start until
10 minutes are filled). Timed, best of ``--repeat`` runs, one process:

- fast: ``compute_indicators(trial)`` + ``compare_paths(trial, perturbed)`` as shipped
  (sample entropy by a vectorised lag scan, Sakoe-Chiba banded DTW with a 10 % radius, one
  numpy step per anti-diagonal);
- baseline: the same indicators with the two expensive parts done the usual way: sample
  entropy by k-d tree pair counting (``scipy.spatial.cKDTree.count_neighbors``, the approach
  of entropy libraries such as antropy) and the full, unbanded O(n m) DTW (same recursion,
  every cell);
- and, on a 1500-sample slice, the pure-python double-loop DTW against the shipped one.

Target: issue 2 sets no time for it (the summary's row has none); the figure is the time of
all indicators, with its ratio to the baseline.

The figures and ratios are printed and, with ``--write``, stored in benchmarks/results/metrics.md
(that file holds only this benchmark's latest run; nothing is written without ``--write``).
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from _machine import cpu_model
from surgpath.data.synthetic import generate_trial
from surgpath.metrics import compare_paths, compute_indicators, dtw_distance, sample_entropy
from surgpath.trajectory import Trajectory

RATE = 30.0
N_SAMPLES = 18000  # 10 minutes at 30 Hz


def ten_minute_trial(seed: int = 0) -> Trajectory:
    """Synthetic trials of mixed skill chained into one continuous 10-minute path."""
    rng = np.random.default_rng(seed)
    pieces: list[np.ndarray] = []
    total = 0
    k = 0
    while total < N_SAMPLES:
        tr = generate_trial(skill=float(rng.uniform(0, 1)), seed=seed * 1000 + k, rate=RATE)
        xy = tr.select(("x", "y")).data
        if pieces:
            xy = xy - xy[0] + pieces[-1][-1]
        pieces.append(xy)
        total += len(xy)
        k += 1
    data = np.concatenate(pieces)[:N_SAMPLES]
    return Trajectory(data, ("x", "y"), rate=RATE, units="mm", meta={"trial_id": "bench10min"})


def perturbed(traj: Trajectory, seed: int = 1) -> Trajectory:
    """A suggestion-like variant: a smooth low-frequency displacement of ~0.2 mm."""
    rng = np.random.default_rng(seed)
    t = traj.times
    shift = np.column_stack(
        [
            0.2 * np.sin(2 * np.pi * (0.05 + 0.02 * k) * t + rng.uniform(0, 2 * np.pi))
            for k in range(2)
        ]
    )
    return traj.replace(data=traj.data + shift)


def kdtree_sample_entropy(x: np.ndarray, m: int = 2, r: float | None = None) -> float:
    """Sample entropy by k-d tree pair counting (Chebyshev metric), the library approach."""
    from numpy.lib.stride_tricks import sliding_window_view
    from scipy.spatial import cKDTree

    tol = 0.2 * float(np.std(x)) if r is None else r
    n_t = x.size - m

    def pairs(templates: np.ndarray) -> int:
        tree = cKDTree(templates)
        return (int(tree.count_neighbors(tree, tol, p=np.inf)) - templates.shape[0]) // 2

    return math.log(pairs(sliding_window_view(x, m)[:n_t]) / pairs(sliding_window_view(x, m + 1)))


def python_dtw(a: np.ndarray, b: np.ndarray) -> float:
    """Pure-python double loop DTW (Euclidean cost), the unoptimised textbook version."""
    n, m = len(a), len(b)
    prev = [math.inf] * (m + 1)
    prev[0] = 0.0
    al, bl = a.tolist(), b.tolist()
    for i in range(1, n + 1):
        cur = [math.inf] * (m + 1)
        ax, ay = al[i - 1]
        for j in range(1, m + 1):
            bx, by = bl[j - 1]
            c = math.hypot(ax - bx, ay - by)
            cur[j] = c + min(prev[j], cur[j - 1], prev[j - 1])
        prev = cur
    return prev[m]


CPU: dict[str, float] = {}


def best_of(fn: Callable[[], object], repeat: int, name: str = "") -> tuple[float, object]:
    """Best wall time of ``repeat`` calls and the last result; best CPU time into ``CPU``."""
    best, best_cpu, out = math.inf, math.inf, None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    CPU[name] = best_cpu
    return best, out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the figures; optionally write the results file."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--repeat", type=int, default=3, help="timed runs, best kept (default 3)")
    ap.add_argument("--write", action="store_true", help="write benchmarks/results/metrics.md")
    args = ap.parse_args(argv)
    print(f"machine: {cpu_model()}, {_cores()} cores", flush=True)

    trial = ten_minute_trial()
    other = perturbed(trial)
    pos, oth = trial.data, other.data
    print(f"trial: {trial.n_samples} samples x {len(trial.channels)} channels at {RATE:g} Hz")

    # ---- fast path, as shipped
    t_ind, ind = best_of(lambda: compute_indicators(trial), args.repeat, "ind")
    t_cmp, cmp_ = best_of(lambda: compare_paths(trial, other, scale=11.71), args.repeat, "cmp")
    fast = t_ind + t_cmp

    # ---- the parts the baseline replaces, timed separately (same inputs)
    spd = np.linalg.norm(np.gradient(pos, 1 / RATE, axis=0, edge_order=2), axis=1)
    t_se_fast, se_fast = best_of(lambda: sample_entropy(spd), args.repeat, "se")
    t_dtw_band, dtw_band = best_of(lambda: dtw_distance(pos, oth, band=0.1), args.repeat, "band")
    t_se_brute, se_brute = best_of(lambda: kdtree_sample_entropy(spd), args.repeat, "kd")
    t_dtw_full, dtw_full = best_of(lambda: dtw_distance(pos, oth, band=None), 1, "full")
    baseline = fast - t_se_fast - t_dtw_band + t_se_brute + t_dtw_full

    # ---- pure-python DTW on a slice
    sl = slice(0, 1500)
    t_py, dtw_py = best_of(lambda: python_dtw(pos[sl], oth[sl]), 1, "py")
    t_np_full_sl, dtw_np_sl = best_of(
        lambda: dtw_distance(pos[sl], oth[sl], band=None), 3, "slfull"
    )
    t_np_band_sl, _ = best_of(lambda: dtw_distance(pos[sl], oth[sl], band=0.1), 3, "slband")

    cpu_fast = CPU["ind"] + CPU["cmp"]
    cpu_base = cpu_fast - CPU["se"] - CPU["band"] + CPU["kd"] + CPU["full"]
    lines = [
        "                                         wall s    cpu s",
        f"compute_indicators (11 indicators)     {t_ind:7.3f}  {CPU['ind']:7.3f}",
        f"compare_paths (banded DTW + circles)   {t_cmp:7.3f}  {CPU['cmp']:7.3f}",
        f"all indicators, fast                   {fast:7.3f}  {cpu_fast:7.3f}",
        f"all indicators, baseline               {baseline:7.3f}  {cpu_base:7.3f}",
        "  (baseline: k-d tree sample entropy + full unbanded DTW)",
        f"speed-up vs baseline                   {baseline / fast:7.1f}x "
        f"{cpu_base / cpu_fast:7.1f}x",
        f"  sample entropy: lag scan {t_se_fast:.3f} s vs k-d tree {t_se_brute:.3f} s wall "
        f"({t_se_brute / t_se_fast:.1f}x; cpu {CPU['kd'] / CPU['se']:.1f}x); "
        f"values {se_fast:.6f} vs {se_brute:.6f}",
        f"  DTW 18000x18000: band 10 % {t_dtw_band:.3f} s vs full {t_dtw_full:.3f} s wall "
        f"({t_dtw_full / t_dtw_band:.1f}x; cpu {CPU['full'] / CPU['band']:.1f}x); values "
        f"{dtw_band:.3f} vs {dtw_full:.3f} mm (band/full - 1 = {dtw_band / dtw_full - 1:.1e})",
        f"  DTW 1500x1500: pure python {t_py:.3f} s vs numpy full {t_np_full_sl:.4f} s "
        f"({t_py / t_np_full_sl:.0f}x) vs numpy band {t_np_band_sl:.4f} s "
        f"({t_py / t_np_band_sl:.0f}x) wall; values {dtw_py:.6f} vs {dtw_np_sl:.6f}",
    ]
    for line in lines:
        print(line)
    print("indicators:", {k: round(v, 5) for k, v in ind.items()})
    print("deviation:", {k: round(cmp_[k], 4) for k in ("mean_deviation", "max_deviation", "dtw")})

    if args.write:
        out = Path(__file__).resolve().parent / "results" / "metrics.md"
        cmd = "python benchmarks/bench_metrics.py " + " ".join(argv or sys.argv[1:])
        text = "\n".join(
            [
                "# Indicator benchmark (bench_metrics.py)",
                "",
                f"Command: `{cmd.strip()}`  ",
                f"Machine: {cpu_model()}, {_cores()} cores (shared with other jobs: noisy)  ",
                f"Python {platform.python_version()}, numpy {np.__version__}  ",
                f"Trial: {trial.n_samples} samples x 2 channels, {RATE:g} Hz (10 minutes), "
                "synthetic capsulorhexis motion; best of "
                f"{args.repeat} (1 run for the full DTW and the pure-python loop); wall and "
                "CPU (process) time, CPU being the steadier figure on a shared machine.",
                "",
                "Baseline: the same indicators with sample entropy by k-d tree pair counting "
                "(scipy cKDTree, the approach of entropy libraries) and the full (unbanded) "
                "O(n m) DTW; the pure-python DTW loop is timed on a 1500-sample slice.",
                "",
                "```",
                *lines,
                "```",
                "",
            ]
        )
        from surgpath.io_utils import atomic_write_text

        atomic_write_text(out, text)
        print(f"wrote {out}")
    return 0


def _cores() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


if __name__ == "__main__":
    sys.exit(main())
