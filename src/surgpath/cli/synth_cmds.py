"""``surgpath synth trajectories``: a synthetic capsulorhexis dataset folder.

(``synth video`` lives in :mod:`surgpath.cli.video_cmds`.)
"""

from __future__ import annotations

import argparse
import sys

from surgpath.cli import Registry
from surgpath.cli.common import print_json, progress_bar
from surgpath.errors import SurgpathInputError

EPILOG = """\
examples:
  surgpath synth trajectories data/synth                 # 40 trials, 8 surgeons, seed 0
  surgpath synth trajectories data/s1 --n 80 --seed 1 --subjects 16
  surgpath synth trajectories data/p --units pupil --rate 25 --json

The folder gets manifest.csv (trial_id,path,label,score,subject,task), trials/<id>.csv
(frame,time_s,x,y: tool tip in mm relative to the pupil centre, x right, y down) with a JSON
sidecar each (skill, pupil diameter, phases, provenance), and synth.json (generator, seed,
parameters, library versions, summary). Surgeons have a fixed skill in [0, 1] (label expert
above 0.5) and trial numbers 1..k, so LOUO and LOSO protocols apply. Same seed, same data.
Read it back with any command that takes a dataset (e.g. `surgpath data summary DIR`).
"""


def register(reg: Registry) -> None:
    """Add ``synth trajectories``: write a synthetic capsulorhexis dataset folder.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the command is added to it.
    """
    p = reg.group_command(
        "synth",
        "trajectories",
        help="write a synthetic capsulorhexis dataset folder (manifest.csv + trajectory CSVs)",
        description=(
            "Generate capsulorhexis tool-tip trajectories from a physical story (regrasp\n"
            "segments of minimum-jerk sub-movements around a 5-6 mm circle, 8-12 Hz tremor,\n"
            "drift; novices with more sub-movements, corrections, pauses and errors) and write\n"
            "them as a dataset folder."
        ),
        epilog=EPILOG,
    )
    p.add_argument("out", metavar="OUT", help="dataset folder to create")
    p.add_argument("--n", type=int, default=40, help="number of trials (default 40)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--rate", type=float, default=30.0, help="sampling rate in Hz (default 30)")
    p.add_argument(
        "--units",
        choices=("mm", "pupil"),
        default="mm",
        help="mm, or pupil (fraction of the pupil diameter; default mm)",
    )
    p.add_argument(
        "--subjects", type=int, default=None, help="number of surgeons (default min(8, N))"
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace OUT if it is a surgpath dataset folder (manifest.csv, trials/, "
        "synth.json and nothing else; it is replaced atomically)",
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=run_trajectories)


def _count(n: int, noun: str) -> str:
    """``"1 trial"``, ``"3 trials"``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def run_trajectories(args: argparse.Namespace) -> int:
    """Run ``synth trajectories``: generate the trials and write them as a dataset folder.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``out`` (the folder), ``--n``, ``--seed``, ``--rate``,
        ``--units``, ``--subjects``, ``--overwrite`` and ``--json``.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    SurgpathInputError
        When the seed is invalid, ``out`` cannot be written, or it is a non-empty folder
        and ``--overwrite`` is not given or it is not a surgpath dataset folder.
    """
    from surgpath.data.csvdir import check_replaceable_dataset
    from surgpath.data.synthetic import check_seed, write_synthetic_dataset
    from surgpath.io_utils import check_output_path, check_replaceable_name

    check_seed(args.seed, "--seed")
    if args.subjects is not None and not 1 <= args.subjects <= max(args.n, 1):
        raise SurgpathInputError(
            f"--subjects must be between 1 and --n ({args.n}), got {args.subjects}"
        )
    out = check_output_path(args.out, folder=True)
    check_replaceable_name(out)
    if out.is_dir() and any(out.iterdir()):
        if not args.overwrite:
            raise SurgpathInputError("folder exists and is not empty (use --overwrite)", path=out)
        check_replaceable_dataset(out)
    with progress_bar("generating trials") as cb:
        record = write_synthetic_dataset(
            out,
            n_trials=args.n,
            seed=args.seed,
            rate=args.rate,
            units=args.units,
            n_subjects=args.subjects,
            progress=cb,
        )
    summary = record["summary"]
    if args.json:
        print_json(
            {
                "out": str(out),
                "trials": summary["trials"],
                "by_label": summary["by_label"],
                "subjects": summary["subjects"],
                "duration_s": summary["duration_s"],
                "seed": record["seed"],
                "rate": record["rate"],
                "units": record["units"],
                "manifest": str(out / "manifest.csv"),
                "synth_json": str(out / "synth.json"),
            }
        )
    else:
        d = summary["duration_s"]
        labels = ", ".join(f"{k} {v}" for k, v in sorted(summary["by_label"].items()))
        print(
            f"wrote {_count(summary['trials'], 'trial')} ({labels}) of "
            f"{_count(len(summary['subjects']), 'surgeon')} to {out}; durations "
            f"{d['min']:.0f}-{d['max']:.0f} s",
            file=sys.stdout,
        )
    return 0
