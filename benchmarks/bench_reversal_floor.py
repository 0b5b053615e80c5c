"""Where the back-and-forth of a novice lives: how many reversals survive a smoothing.

Issue 4 asks the suggestion to reduce the back-and-forth indicator (direction reversals of
the voluntary path, :func:`surgpath.metrics.path.back_and_forth`) by at least 30 % at
b/a = 5, while the intent (the novice's motion below ``DEFAULT_BAND_EDGES_HZ[0]`` = 0.5 Hz)
is kept. This benchmark measures, on the demo's synthetic data (40 trials, seed 0, its 20
novice trials), the indicator after removing *everything* above a frequency, which is the
far end of what an attenuation-only suggestion can do:

* ``butterworth < f``: the path's own band split (:func:`surgpath.transfer.basis.band_split`)
  with every band above ``f`` removed, as the optimiser's attenuation ``r = 1`` would;
* ``gaussian f``: a Gaussian smoothing with its -3 dB point at ``f`` (no ringing);
* the mean reduction against the novice's own count (baseline named: the novice path).

If removing all motion above 1-2 Hz does not reduce the count by 30 %, the reversals are
part of the route below that frequency (regrasp strokes, slow overshoot-and-back):
attenuation cannot meet the target, only the suggestion's small capped correction of the
route itself (within the deviation budget) can.

It then prints the **reversal rate** (reversals per second and per unit of voluntary path
length) of experts and novices, on the synthetic data and, where a JIGSAWS release is given
or found (``$SURGPATH_JIGSAWS``, else ``shared/data/jigsaws`` beside the repository, found
from this script's location, not the working folder), on its trials by self-reported skill
letter (each arm's ``x, y, z``), with the expert/novice ratio (baseline named: the novice rate). A
suggestion keeps the novice's timing, so an expert's *rate* is what it can inject: where the
rates match, the experts' lower counts come from their shorter trials, not from fewer
corrections per second.

Target (issue 4): >= 30 % fewer reversals at b/a 5 while the motion below 0.5 Hz is kept;
this benchmark measures the floor that target meets, it does not construct paths.

Run: ``python benchmarks/bench_reversal_floor.py [--seed 0] [--n 40] [--jigsaws DIR]``
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter1d

from _machine import cpu_model
from surgpath.data.jigsaws import load_jigsaws
from surgpath.data.synthetic import generate_dataset
from surgpath.metrics.kinematics import voluntary_positions
from surgpath.metrics.path import back_and_forth, path_length
from surgpath.trajectory import Trajectory
from surgpath.transfer.basis import DEFAULT_BAND_EDGES_HZ, band_split

# a Gaussian of standard deviation sigma (s) is at -3 dB at f = GAUSS_3DB / sigma (Hz)
GAUSS_3DB = float(np.sqrt(np.log(2.0) / 2.0) / np.pi)
REPO = Path(__file__).resolve().parents[1]


def reversals(pos: np.ndarray, rate: float) -> int:
    """The back-and-forth indicator of ``compute_indicators`` (voluntary path, 5 Hz)."""
    return back_and_forth(voluntary_positions(pos, rate))


def rates(trajs: list[Trajectory], channels: list[list[str]]) -> tuple[float, float, float]:
    """Mean count, reversals per second and per unit voluntary path length (pooled)."""
    count = seconds = length = 0.0
    n = 0
    for t in trajs:
        for ch in channels:
            vol = voluntary_positions(t.select(ch).data, t.rate)
            count += back_and_forth(vol)
            seconds += t.duration
            length += path_length(vol)
            n += 1
    return count / n, count / seconds, count / length


def print_rates(name: str, groups: dict[str, list[Trajectory]], channels: list[list[str]]) -> None:
    """One line per group, then the expert / novice ratios of the rates."""
    got = {k: rates(v, channels) for k, v in groups.items() if v}
    for k, (c, per_s, per_len) in got.items():
        print(f"  {name} {k:8s} ({len(groups[k])} trials): {c:5.2f} reversals, "
              f"{per_s:.3f} per s, {per_len:.4f} per unit path")  # fmt: skip
    if "expert" in got and "novice" in got:
        e, nv = got["expert"], got["novice"]
        print(f"  {name} expert / novice (baseline: the novice): count {e[0] / nv[0]:.2f}, "
              f"per second {e[1] / nv[1]:.2f}, per unit path {e[2] / nv[2]:.2f}")  # fmt: skip


def variants(pos: np.ndarray, rate: float) -> dict[str, np.ndarray]:
    """The novice path with everything above a frequency removed, several ways."""
    low, bands = band_split(pos, rate, DEFAULT_BAND_EDGES_HZ)
    out = {}
    for k, f in enumerate(DEFAULT_BAND_EDGES_HZ[:4]):
        out[f"butterworth < {f:g} Hz"] = low + bands[:k].sum(axis=0)
    for f in (0.5, 1.0, 2.0):
        sigma = GAUSS_3DB / f * rate
        out[f"gaussian {f:g} Hz"] = gaussian_filter1d(pos, sigma, axis=0, mode="nearest")
    return out


def default_jigsaws() -> Path:
    """``$SURGPATH_JIGSAWS``, else ``shared/data/jigsaws`` beside the repository."""
    env = os.environ.get("SURGPATH_JIGSAWS")
    return Path(env) if env else REPO.parent / "shared" / "data" / "jigsaws"


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows the whole docstring)."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seed", type=int, default=0, help="dataset seed (default 0)")
    ap.add_argument("--n", type=int, default=40, help="synthetic trials (default 40)")
    ap.add_argument(
        "--jigsaws",
        type=Path,
        default=default_jigsaws(),
        help="JIGSAWS release (default $SURGPATH_JIGSAWS, else ../shared/data/jigsaws "
        "beside the repository)",
    )
    return ap


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring)."""
    args = build_parser().parse_args(argv)
    t0 = time.perf_counter()
    data = generate_dataset(args.n, seed=args.seed)
    novices = [t for t in data if t.label == "novice"]
    experts = [t for t in data if t.label == "expert"]
    base = np.array([reversals(t.data, t.rate) for t in novices], dtype=float)
    exp = np.array([reversals(t.data, t.rate) for t in experts], dtype=float)
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores; "
          f"data: generate_dataset({args.n}, seed={args.seed}), "
          f"{len(novices)} novice / {len(experts)} expert trials")  # fmt: skip
    print(f"back-and-forth, novice paths (baseline): mean {base.mean():.2f} "
          f"(min {base.min():.0f}, max {base.max():.0f}); "
          f"experts: mean {exp.mean():.2f}")  # fmt: skip
    counts: dict[str, list[int]] = {}
    for t in novices:
        for name, p in variants(t.data, t.rate).items():
            counts.setdefault(name, []).append(reversals(p, t.rate))
    for name, c in counts.items():
        c = np.asarray(c, dtype=float)
        red = 100.0 * (1.0 - c.sum() / base.sum())
        per = 100.0 * np.mean(1.0 - c / np.maximum(base, 1.0))
        fewer = int(np.sum(c < base))
        more = int(np.sum(c > base))
        print(f"  {name:22s} mean {c.mean():5.2f}: {red:+6.1f} % fewer in total "
              f"(mean per trial {per:+6.1f} %; fewer on {fewer}, more on {more} of "
              f"{len(c)}); ratio to the novice {c.sum() / base.sum():.2f}")  # fmt: skip
    print("reversal rates (a suggestion keeps the novice's timing):")
    print_rates("synthetic", {"expert": experts, "novice": novices}, [["x", "y"]])
    if args.jigsaws.is_dir():
        trials = load_jigsaws(args.jigsaws).trajectories
        letters = {"expert": "E", "intermediate": "I", "novice": "N"}
        groups = {k: [t for t in trials if t.meta.get("skill_letter") == v]
                  for k, v in letters.items()}  # fmt: skip
        arms = [[f"{a}_x", f"{a}_y", f"{a}_z"] for a in ("left", "right")]
        print_rates("JIGSAWS", groups, arms)
    else:
        print(f"  JIGSAWS: no release at {args.jigsaws} (skipped)")
    print(f"target of issue 4: >= 30 % fewer at b/a 5 while keeping the motion below "
          f"{DEFAULT_BAND_EDGES_HZ[0]:g} Hz; {time.perf_counter() - t0:.1f} s")  # fmt: skip


if __name__ == "__main__":
    main()
