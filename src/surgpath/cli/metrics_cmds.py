"""``surgpath metrics``: the model-free motion indicators of one trajectory CSV."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from surgpath.cli import Registry
from surgpath.cli.common import print_json
from surgpath.errors import SurgpathInputError
from surgpath.io_utils import json_finite
from surgpath.metrics import INDICATORS, arm_indicators, compute_indicators
from surgpath.metrics.indicators import tremor_band_missing
from surgpath.metrics.tremor import seconds_hint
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
  surgpath metrics data/synth/trials/S01_T01.csv --json \\
      | python -c "import json,sys; print(json.load(sys.stdin)['sparc'])"
  surgpath data export ../shared/data/jigsaws --trial Knot_Tying_B001 --out b001.csv
  surgpath metrics b001.csv                 (both arms, a column each)
  surgpath metrics b001.csv --channels left_x,left_y,left_z

A file without x,y[,z] but with arm groups (P_x,P_y[,P_z], e.g. left_* and right_* of a
JIGSAWS export) gets every arm's indicators, and a "joined" column: the arms' travel,
sub-movements and reversals summed, smoothness and entropies averaged, the tremor ratio of
all their powers together (what suggest, evaluate and their reports use for such a path);
--json then holds them under "arms" ({"left": {...}, "right": {...}}) and "joined" instead
of at the top level. The units are the positions': --channels naming other channels (e.g.
gripper) shows their unit as "u" ("units": null in --json).

At 12 Hz or less the tremor band 6-12 Hz lies above the Nyquist frequency: the tremor ratio
is shown as n/a (null in --json, the reason under "unmeasured") and the rest is measured.
JSON has no infinity: an infinite indicator (LDLJ of a path without jerk, a line at
constant speed: inf in the table) is null in --json and named under "infinite" with its
sign ({"ldlj": "+inf"}; per arm "left.ldlj").
"""


def register(reg: Registry) -> None:
    """Add ``surgpath metrics``: the motion indicators of one trajectory CSV.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the command is added to it.
    """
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
        help="comma-separated position channels to use (default: x,y[,z], else every arm)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def _indicators(traj, channels: list[str] | None, path: str) -> dict[str, float]:
    try:
        return compute_indicators(traj, channels=channels, low_rate="nan")
    except SurgpathInputError as err:
        if err.path is None:
            raise SurgpathInputError(err.message, path=path) from None
        raise


def _shown(key: str, value: float) -> str:
    if np.isnan(value):  # not measurable at this rate (see "unmeasured")
        return "n/a"
    return f"{value:.0f}" if INDICATORS[key].unit == "count" else f"{value:.6g}"


def run(args: argparse.Namespace) -> int:
    """Read the trajectory, compute the indicators (per arm where it has arms), print them.

    Without ``--channels`` the positions are ``x,y[,z]``, else every arm's ``P_x,P_y[,P_z]``
    group, with a ``joined`` column over the arms when there are several.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``trajectory`` (the CSV), ``--channels`` (comma-separated
        channels to use instead) and ``--json`` (one JSON object on stdout instead of the
        table).

    Returns
    -------
    int
        The exit code, 0 (also when the rate is too low for the tremor band: the tremor
        ratio is then n/a, and ``unmeasured`` in ``--json`` says why).

    Raises
    ------
    SurgpathInputError
        When ``--channels`` names no channel (``--channels ""`` included), or, without it,
        the file has no position channels or only some of ``x, y`` (``x`` alone: pass
        ``--channels x`` to measure one axis).
    """
    traj = read_trajectory(args.trajectory)
    if args.channels is not None:  # given, even as "": an empty list is not the default
        channels = [c.strip() for c in args.channels.split(",") if c.strip()]
        if not channels:
            raise SurgpathInputError(f"--channels names no channel: {args.channels!r}")
        groups = {"": tuple(channels)}
    else:
        groups = traj.position_groups()
        if "" in groups:
            if not {"x", "y"} <= set(groups[""]):  # the default is x,y[,z]
                raise SurgpathInputError(
                    f"the default positions are x,y[,z] but the file has only "
                    f"{','.join(groups[''])} of them; pass --channels "
                    f"{','.join(groups[''])} to measure that",
                    path=args.trajectory,
                )
            groups = {"": groups[""]}
        if not groups:
            raise SurgpathInputError(
                f"no position channels (x,y[,z] or P_x,P_y[,P_z]) among "
                f"{','.join(traj.channels)}; pass --channels NAME,NAME",
                path=args.trajectory,
            )
    per = {g: _indicators(traj, list(ch), args.trajectory) for g, ch in groups.items()}
    joined = arm_indicators(traj, groups, each=per, low_rate="nan") if len(groups) > 1 else None
    missing = tremor_band_missing(traj.rate)
    unmeasured = {"tremor_power_ratio": missing} if missing else {}
    used = [c for ch in groups.values() for c in ch]
    # a --channels choice of other channels than positions has its own units
    units = traj.units if set(used) <= set(traj.unit_channels()) else None
    info = {
        "file": str(args.trajectory),
        "trial_id": traj.trial_id,
        "n_samples": traj.n_samples,
        "duration_s": traj.duration,
        "rate_hz": traj.rate,
        "units": units,
        "channels": used,
        "unmeasured": unmeasured,
        # JSON has no infinity: an infinite value is null there, and named here with its
        # sign (LDLJ is +inf for a path without jerk, a line at constant speed)
        "infinite": {
            (key if g == "" else f"{g}.{key}"): ("+inf" if v > 0 else "-inf")
            for g, values in {**per, **({"joined": joined} if joined else {})}.items()
            for key, v in values.items()
            if np.isinf(v)
        },
    }
    if args.json:
        if "" in per:
            print_json({**json_finite(per[""]), **info})
        else:
            arms = {"arms": {g: json_finite(v) for g, v in per.items()}}
            print_json({**arms, **({"joined": json_finite(joined)} if joined else {}), **info})
        return 0
    out = sys.stdout
    shown_units = (
        traj.units
        if units is not None
        else f"u = their own unit: {traj.units} is that of the positions only"
    )
    out.write(
        f"{args.trajectory}: {traj.n_samples} samples, {traj.duration:.2f} s at "
        f"{traj.rate:g} Hz{seconds_hint(traj.rate)}, channels {','.join(used)} "
        f"({shown_units})\n"
    )
    keys = list(next(iter(per.values())))
    if joined is not None:
        per = {**per, "joined": joined}
    width = max(len(k) for k in keys)
    names = list(per)
    if names != [""]:
        heads = "".join(f"{g:>12} " for g in names)
        out.write(f"  {'':<{width}}  {heads}\n")
    for key in keys:
        ind = INDICATORS[key]
        unit = ind.unit.replace("{u}", units or "u")
        cells = "".join(f"{_shown(key, per[g][key]):>12} " for g in names)
        out.write(f"  {key:<{width}}  {cells}{unit:<8} {ind.better} is better: {ind.description}\n")
    for key, why in unmeasured.items():
        out.write(f"  n/a: {key} {why}; this file is sampled at {traj.rate:g} Hz\n")
    return 0
