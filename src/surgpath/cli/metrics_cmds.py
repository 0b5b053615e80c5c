"""``surgpath metrics``: the model-free motion indicators of one trajectory CSV."""

from __future__ import annotations

import argparse
import math
import sys

from surgpath.cli import Registry
from surgpath.cli.common import print_json
from surgpath.errors import SurgpathInputError
from surgpath.metrics import INDICATORS, compute_indicators
from surgpath.trajectory import read_trajectory

EPILOG = """\
indicators (DESIGN.md §5), in the trajectory's units:
  sparc                spectral arc length of the speed (closer to 0 = smoother)
  ldlj                 log dimensionless jerk of the velocity (higher = smoother)
  path_length          length of the path
  submovements         peaks of the 5 Hz low-passed speed (prominence >= 10 % of its p95)
  idle_fraction        share of time with low-passed speed < 5 % of its p95
  tremor_power_ratio   Welch position power 6-12 Hz (below Nyquist) over 0-2 Hz
  speed_energy         mean squared speed
  spectral_smoothness  RMS frequency of the velocity spectrum, Hz (lower = smoother)
  sample_entropy       sample entropy of the speed, m=2, r=0.2 sd (lower = more predictable)
  spectral_entropy     normalised entropy of the velocity spectrum, 0-1
  back_and_forth       direction reversals (> 90 deg) of the low-passed path, 2 % hysteresis

examples:
  surgpath synth trajectories data/synth --n 4
  surgpath metrics data/synth/trials/S01_T01.csv
  surgpath metrics T.csv --json | python -c "import json,sys; print(json.load(sys.stdin)['sparc'])"
  surgpath data export ../shared/data/jigsaws --trial Knot_Tying_B001 --out b001.csv
  surgpath metrics b001.csv --channels left_x,left_y,left_z
"""


def _channel_groups(channels: list[str]) -> list[str]:
    """``prefix_x,prefix_y[,prefix_z]`` groups among the channels (e.g. a JIGSAWS export)."""
    groups = []
    for name in channels:
        if name.endswith("_x") and f"{name[:-2]}_y" in channels:
            axes = ("x", "y", "z") if f"{name[:-2]}_z" in channels else ("x", "y")
            groups.append(",".join(f"{name[:-2]}_{a}" for a in axes))
    return groups


def register(reg: Registry) -> None:
    """Add ``surgpath metrics``."""
    p = reg.command(
        "metrics",
        help="motion indicators of a trajectory CSV (smoothness, tremor, entropy, path)",
        description=(
            "Compute the model-free motion indicators of one trajectory CSV "
            "(frame,time_s,x,y[,z],...; sidecar JSON for rate and units)."
        ),
        epilog=EPILOG,
    )
    p.add_argument("trajectory", metavar="TRAJECTORY.csv", help="a trajectory CSV")
    p.add_argument(
        "--channels",
        help="comma-separated position channels to use (default: x,y[,z])",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read the trajectory, compute the indicators, print them."""
    traj = read_trajectory(args.trajectory)
    channels = None
    if args.channels:
        channels = [c.strip() for c in args.channels.split(",") if c.strip()]
        if not channels:
            raise SurgpathInputError(f"--channels names no channel: {args.channels!r}")
    elif not traj.position_channels:
        groups = _channel_groups(list(traj.channels))
        hint = " or ".join(f"--channels {g}" for g in groups) or "--channels NAME,NAME"
        raise SurgpathInputError(
            f"no x,y[,z] position channels (it has {','.join(traj.channels)}); pass {hint}",
            path=args.trajectory,
        )
    try:
        values = compute_indicators(traj, channels=channels)
    except SurgpathInputError as err:
        if err.path is None:
            raise SurgpathInputError(err.message, path=args.trajectory) from None
        raise
    used = channels or list(traj.position_channels)
    if args.json:
        # strict JSON has no inf/NaN: an undefined indicator is null
        finite = {k: (v if math.isfinite(v) else None) for k, v in values.items()}
        print_json(
            {
                **finite,
                "file": str(args.trajectory),
                "trial_id": traj.trial_id,
                "n_samples": traj.n_samples,
                "duration_s": traj.duration,
                "rate_hz": traj.rate,
                "units": traj.units,
                "channels": used,
            }
        )
        return 0
    out = sys.stdout
    out.write(
        f"{args.trajectory}: {traj.n_samples} samples, {traj.duration:.2f} s at "
        f"{traj.rate:g} Hz, channels {','.join(used)} ({traj.units})\n"
    )
    width = max(len(k) for k in values)
    for key, value in values.items():
        info = INDICATORS[key]
        unit = info.unit.replace("{u}", traj.units)
        shown = f"{value:.0f}" if info.unit == "count" else f"{value:.6g}"
        out.write(
            f"  {key:<{width}}  {shown:>12} {unit:<8} {info.better} is better: {info.description}\n"
        )
    return 0
