"""``surgpath reference``: build an expert reference once, reuse it for many trainees."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from surgpath.cli import Registry
from surgpath.cli.common import add_teacher_arguments, print_json

EPILOG = """\
The reference holds what the path optimiser matches (DESIGN.md §4): the mean Gram matrix
of every hidden layer of the guide over all windows of the expert paths, a sample of
per-window feature vectors with a kernel bandwidth (MMD²), the experts' speed and
acceleration range (the plausibility bound; for two instruments, each arm's own range as
well) and their turning back per unit path. It is
tied to the model it was built with: using it with another model is refused.

examples:
  surgpath reference models/guide --expert E1.csv --expert E2.csv --out refs/experts
  surgpath suggest models/guide --novice N.csv --reference refs/experts --out P.csv
  surgpath stream models/guide --reference refs/experts --novice N.csv
"""


def register(reg: Registry) -> None:
    """Add ``surgpath reference``: build and save the expert reference of expert paths.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the command is added to it.
    """
    p = reg.command(
        "reference",
        help="build and save the expert reference (feature statistics) of expert paths",
        description=(
            "Build the expert reference of one or several expert trajectories through a "
            "guide model and save it to a folder, for `suggest --reference` and "
            "`stream --reference`."
        ),
        epilog=EPILOG,
    )
    p.add_argument("model", metavar="MODEL_DIR", help="the guide skill model folder")
    add_teacher_arguments(p, saved=False)
    p.add_argument("--out", required=True, metavar="REF_DIR", help="reference folder to write")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load the model and the experts, build the reference, save it, describe it.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``model`` (the guide's folder), ``--expert`` (one or more
        expert trajectory CSVs), ``--out`` (the reference folder, replaced only when it
        holds a reference) and ``--json`` (one JSON object on stdout instead of the text).

    Returns
    -------
    int
        The exit code, 0.
    """
    import torch

    from surgpath.io_utils import check_replaceable
    from surgpath.skill.store import load_model
    from surgpath.trajectory import read_trajectory
    from surgpath.transfer.guide import as_guide
    from surgpath.transfer.reference import build_reference

    torch.set_num_threads(1)  # small networks: one thread is fastest and robust to load
    out = check_replaceable(args.out, "reference.json", "expert reference")
    guide = as_guide(load_model(args.model))
    guide.source = str(args.model)  # named in an error about its features
    experts = [read_trajectory(e) for e in args.expert]
    ref = build_reference(guide, experts)
    from surgpath.cli.common import note_slow_experts

    note_slow_experts(experts, guide.rate)
    ref.save(out)
    info = {
        "out": str(out),
        "model": str(Path(args.model).resolve()),
        "experts": ref.experts,
        "expert_files": [str(Path(e).resolve()) for e in args.expert],
        "channels": list(ref.channels),
        "rate_hz": ref.rate,
        "units": ref.units,
        "window": ref.window,
        "layers": ref.layers,
        "n_windows": ref.meta["n_windows"],
        "speed_max": ref.speed_max,
        "accel_max": ref.accel_max,
        "arm_limits": ref.arm_limits,
        "reversal_density": ref.reversal_density,
        "guide_fingerprint": ref.meta["guide_fingerprint"],
    }
    if args.json:
        print_json(info)
        return 0
    w = sys.stdout.write
    w(f"expert reference written to {out}\n")
    w(f"  experts      {', '.join(ref.experts)} ({ref.meta['n_windows']} windows)\n")
    w(f"  channels     {','.join(ref.channels)} at {ref.rate:g} Hz ({ref.units})\n")
    w(f"  layers       {', '.join(ref.layers)}\n")
    w(f"  speed range  up to {ref.speed_max:.4g} {ref.units}/s, ")
    w(f"acceleration up to {ref.accel_max:.4g} {ref.units}/s²\n")
    for name, arm in ref.arm_limits.items():
        w(f"    {name:<10} up to {arm['speed_max']:.4g} {ref.units}/s, ")
        w(f"acceleration up to {arm['accel_max']:.4g} {ref.units}/s² (this arm alone)\n")
    w(f"  model        {args.model} (weights {str(ref.meta['guide_fingerprint'])[:12]}…)\n")
    return 0
