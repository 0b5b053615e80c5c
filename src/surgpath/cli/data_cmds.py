"""``surgpath data summary``, ``export`` and ``resample``: inspect and export data sets, and
bring a trajectory to another rate."""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from surgpath.cli.common import command_line, fill_loaded_gaps, print_json, progress_bar
from surgpath.data import FORMATS, load_source
from surgpath.errors import SurgpathInputError
from surgpath.io_utils import library_versions
from surgpath.trajectory import Trajectory, write_trajectory

SUMMARY_EPILOG = """\
examples:
  surgpath data summary ../shared/data/jigsaws
  surgpath data summary ../shared/data/jigsaws --task Knot_Tying --json
  surgpath data summary cataract_lmm/ --format cataract-lmm --threshold 3.8
  surgpath data summary synth_out/            # a dataset folder with manifest.csv

The format is detected from the layout: JIGSAWS task folders (<Task>/kinematics/AllGestures),
Cataract-LMM tracking JSONs (+ skill_scores.csv), or the project's CSV dataset folders.
Missing or empty files and trials without labels are listed as problems, not errors.
--json prints one object: trials, by_label, by_task, by_subject, problems, notes (and more).
"""

EXPORT_EPILOG = """\
examples:
  surgpath data export ../shared/data/jigsaws --trial Knot_Tying_B001 --out b001.csv
  surgpath data export ../shared/data/jigsaws --trial Suturing_D003 --arms slave_right \\
      --fields xyz,linear_velocity --out d003.csv
  surgpath data export cataract_lmm/ --trial TR_0042_S1_P03 --out clip42.csv

Writes a trajectory CSV (frame,time_s,<channels>) and its JSON sidecar (metadata, source,
library versions); gaps (e.g. frames with the tool invisible) are empty cells. An existing
--out (or its <stem>.json) is replaced only with --overwrite, and never when it is not a
trajectory's (a manifest.csv, a *.truth.csv, a synth.json, a synthetic video's sidecar).
The sidecar's units are those of the position channels; with other --fields (velocities,
rotation entries, the gripper), meta.units_apply_to lists the channels they apply to.
"""

RESAMPLE_EPILOG = """\
examples:
  surgpath data resample eye.tool.csv --rate 30 --out eye.tool.30hz.csv  # a 25 fps video's path
  surgpath data resample S06_T01.csv --rate 25 --out S06_T01.25hz.csv --json
  surgpath data resample kin_1khz.csv --rate 30 --out kin_30hz.csv

Every channel is resampled (polyphase, anti-aliased: scipy.signal.resample_poly, as the
skill models resample; the line through each channel's end samples is taken out first and
added back exactly, so a straight line stays one). The new times start at the input's first
time and step by 1/HZ (going up in rate, the last few may lie up to one input period past
the input's last time, on the line through the ends, as resample_poly gives them); the
frames are renumbered from 0, so the frame numbers of a video no longer apply. Units and
metadata are kept; the sidecar's provenance records the input file (path, SHA-256, rate,
first and last frame), the new rate, the method, the command line and the library versions.
Any ratio the filter reaches exactly is accepted (29.97 to 30 is 1000/999); a note says
when a downsampling loses the tremor band 6-12 Hz of `surgpath metrics`.
Uneven times (no row missing, but samples 20, 40 and 80 ms apart, or a logger's jitter
beyond a quarter period) are refused as rows dropped would be, unless --max-step-s S
allows steps up to S seconds: then every channel is interpolated linearly at the samples'
own times (no anti-aliasing filter; the sidecar says so):
  surgpath data resample phone.tool.csv --rate 30 --max-step-s 0.1 --out phone.30hz.csv
Refused (exit 2, nothing written): empty or NaN samples (rows where a tracker lost the
target: fill or cut them first), times that are not one regular grid (rows dropped), a
--rate outside 1-100000 Hz or not a number, a ratio the filter cannot reach exactly, the
input's own rate (nothing to do: use the file as it is), fewer than 2 samples, more than 10
million new samples, an --out that is not a .csv, is the input or its sidecar, or a trial a
data set's manifest.csv lists. An existing --out is replaced only when it is an earlier
output of this command (its sidecar's provenance kind surgpath-resampled).
"""


def _add_source_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", type=Path, help="data folder or file (see below)")
    # no argparse `choices`: the loader checks the name and says so in one line
    p.add_argument(
        "--format",
        metavar="{" + ",".join(FORMATS) + "}",
        help="data format (default: detected)",
    )
    p.add_argument(
        "--task",
        action="append",
        metavar="TASK",
        help="keep only this task (repeat, or comma-separate, for several)",
    )
    g = p.add_argument_group("JIGSAWS options")
    g.add_argument(
        "--arms",
        default=None,
        help="comma-separated arms: slave_left,slave_right (default), master_left, master_right",
    )
    g.add_argument(
        "--fields",
        default=None,
        help="comma-separated: xyz (default), rotation, linear_velocity, "
        "rotational_velocity, gripper",
    )
    g = p.add_argument_group("Cataract-LMM options")
    g.add_argument("--scores", type=Path, help="skill_scores.csv (default: found in SOURCE)")
    g.add_argument(
        "--threshold", type=float, help="mean score at or above which a clip is expert (3.65)"
    )
    g.add_argument(
        "--reference", help="instrument_id(s) of the pupil/cornea, comma-separated (pupil,cornea)"
    )
    g.add_argument("--tool", help="instrument_id of the tool (default: the most visible other)")
    g.add_argument("--units", choices=("mm", "pupil"), help="output units (mm)")
    g = p.add_argument_group("CSV options")
    g.add_argument("--allow-nan", action="store_true", help="accept gaps (empty cells)")


def _csv_list(text: str | None, option: str) -> list[str] | None:
    """The names of a comma-separated option; an empty name (``,xyz``, ``a,,b``) is refused,
    as it is most likely a name lost in typing."""
    if text is None:
        return None
    items = [t.strip() for t in text.split(",")]
    if not any(items):
        raise SurgpathInputError(f"{option}: empty list {text!r}")
    if not all(items):
        raise SurgpathInputError(f"{option}: an empty name in the list {text!r}")
    return items


def _load(args: argparse.Namespace, description: str) -> Any:
    options: dict[str, Any] = {}
    arms, fields = _csv_list(args.arms, "--arms"), _csv_list(args.fields, "--fields")
    if arms is not None:
        options["arms"] = arms
    if fields is not None:
        options["fields"] = fields
    if args.scores is not None:
        options["scores"] = args.scores
    if args.threshold is not None:
        options["threshold"] = args.threshold
    if args.reference is not None:
        options["reference"] = _csv_list(args.reference, "--reference")
    if args.tool is not None:
        options["tool"] = args.tool
    if args.units is not None:
        options["units"] = args.units
    if args.allow_nan:
        options["allow_nan"] = True
    tasks = None
    if args.task:
        tasks = [t for item in args.task for t in _csv_list(item, "--task") or []]
    with progress_bar(description) as cb:
        return load_source(args.source, format=args.format, tasks=tasks, progress=cb, **options)


def summarize(trajs: list[Trajectory], problems: list[str], fmt: str) -> dict[str, Any]:
    """Build the ``data summary`` object: counts by label, task and subject, problems, notes.

    Problem lines that start with :data:`surgpath.data.csvdir.NOTE_PREFIX` (e.g. a trial
    file the manifest does not list) go to ``notes``, without the prefix.

    Parameters
    ----------
    trajs : list of Trajectory
        The loaded trials.
    problems : list of str
        The loader's problem lines (notes among them).
    fmt : str
        The data format the trials were read as (recorded as ``format``).

    Returns
    -------
    dict
        ``format``, ``trials``, ``by_label`` (unlabelled trials under ``"none"``),
        ``by_task``, ``by_subject``, ``samples``, ``seconds``, ``channels``, ``units``,
        ``unit_channels`` (the channels the units apply to: positions; a gripper angle or a
        rotation entry has its own), ``rates`` (Hz, each rate once: more than one is a data
        set of mixed rates), ``score_range`` (``[min, max]``, or None without scores),
        ``problems`` and ``notes``.
    """
    from surgpath.data.csvdir import NOTE_PREFIX

    notes = [p[len(NOTE_PREFIX) :] for p in problems if p.startswith(NOTE_PREFIX)]
    problems = [p for p in problems if not p.startswith(NOTE_PREFIX)]
    by_label = Counter(t.label or "none" for t in trajs)
    scores = [t.score for t in trajs if t.score is not None]
    return {
        "format": fmt,
        "trials": len(trajs),
        "by_label": dict(sorted(by_label.items())),
        "by_task": dict(sorted(Counter(t.task for t in trajs).items())),
        "by_subject": dict(sorted(Counter(t.subject for t in trajs).items())),
        "samples": int(sum(t.n_samples for t in trajs)),
        "seconds": float(sum(t.duration for t in trajs)),
        "channels": sorted({c for t in trajs for c in t.channels}),
        "units": sorted({t.units for t in trajs}),
        "unit_channels": sorted({c for t in trajs for c in t.unit_channels()}),
        "rates": sorted({round(float(t.rate), 6) for t in trajs}),
        "score_range": [min(scores), max(scores)] if scores else None,
        "problems": list(problems),
        "notes": notes,
    }


def _print_table(summary: dict[str, Any]) -> None:
    out = sys.stdout
    units = ",".join(summary["units"])
    if set(summary["unit_channels"]) != set(summary["channels"]):
        units = (
            f"{units} for {','.join(summary['unit_channels']) or 'no channel'}; the others "
            "in their own units"
        )
    rates = summary["rates"]
    at = (
        f"{rates[0]:g} Hz"
        if len(rates) == 1
        else f"mixed rates {', '.join(f'{r:g}' for r in rates)} Hz"
    )
    out.write(
        f"{summary['trials']} trials ({summary['format']}), {summary['samples']} samples, "
        f"{summary['seconds']:.1f} s at {at}, channels {','.join(summary['channels'])} "
        f"[{units}]\n"
    )
    for key, title in (("by_label", "label"), ("by_task", "task"), ("by_subject", "subject")):
        counts = summary[key]
        if not counts:
            continue
        width = max(len(title), *(len(str(k)) for k in counts))
        out.write(f"\n{title:<{width}}  trials\n")
        for k, v in counts.items():
            out.write(f"{k!s:<{width}}  {v:>6}\n")
    if summary["score_range"]:
        lo, hi = summary["score_range"]
        out.write(f"\nscores {lo:g} .. {hi:g}\n")
    if summary["problems"]:
        out.write(f"\n{len(summary['problems'])} problem(s):\n")
        for p in summary["problems"]:
            out.write(f"  - {p}\n")
    if summary["notes"]:
        out.write(f"\n{len(summary['notes'])} note(s):\n")
        for p in summary["notes"]:
            out.write(f"  - {p}\n")


def cmd_summary(args: argparse.Namespace) -> int:
    """Run ``surgpath data summary``: load a data set and print its counts and problems.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``source``, ``--format``, ``--task``, the format's options
        and ``--json`` (one JSON object on stdout instead of the table).

    Returns
    -------
    int
        The exit code, 0; bad input raises :class:`~surgpath.errors.SurgpathInputError`.
    """
    res = _load(args, "loading")
    summary = summarize(res.trajectories, res.problems, res.format)
    if args.json:
        print_json(summary)
    else:
        _print_table(summary)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """Run ``surgpath data export``: write one trial of a data set as a trajectory CSV.

    The output is checked before the data set is loaded; the CSV gets a JSON sidecar with
    the trial's metadata and provenance.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``source`` and its loader options, ``--trial``, ``--out``
        (a ``.csv``), ``--overwrite`` and ``--json``.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    SurgpathInputError
        When ``--out`` is not a ``.csv`` or may not be written, or there is no such trial
        (the message names up to five similar trial ids).
    """
    if args.out.suffix.lower() != ".csv":
        raise SurgpathInputError("--out must end in .csv", path=args.out)
    from surgpath.data.csvdir import check_trajectory_out
    from surgpath.io_utils import check_output_path

    check_output_path(args.out)
    check_trajectory_out(args.out, overwrite=args.overwrite)
    res = _load(args, "loading")
    match = [t for t in res.trajectories if t.trial_id == args.trial]
    if not match:
        ids = [t.trial_id for t in res.trajectories]
        near = [i for i in ids if args.trial.lower() in i.lower()][:5] or ids[:5]
        raise SurgpathInputError(
            f"no trial {args.trial!r} in {args.source} ({len(ids)} trials; e.g. "
            f"{', '.join(repr(i) for i in near)})"
        )
    traj = match[0]
    if args.fill_gaps_s is not None:
        (traj,) = fill_loaded_gaps([traj], args)
    # say where other channels (velocities, rotation entries, the gripper) come with them
    positions = list(traj.unit_channels())
    others = [c for c in traj.channels if c not in positions]
    if others:
        traj = traj.with_meta(units_apply_to=positions)
    provenance = {
        "command": "surgpath data export",
        "source": str(args.source),
        "format": res.format,
        "trial": args.trial,
        "fill_gaps_s": args.fill_gaps_s,
        "versions": library_versions(),
    }
    path = write_trajectory(traj, args.out, provenance=provenance)
    if args.json:
        print_json(
            {
                "trial_id": traj.trial_id,
                "out": str(path),
                "n_samples": traj.n_samples,
                "channels": list(traj.channels),
                "rate": traj.rate,
                "units": traj.units,
                "units_apply_to": positions,
                "label": traj.label,
                "score": traj.score,
            }
        )
    else:
        where = (
            f"[{traj.units}]"
            if not others
            else f"[{traj.units} for {','.join(positions) or 'no channel'}; "
            f"{','.join(others)} in their own units]"
        )
        print(
            f"wrote {path} ({traj.n_samples} samples, {','.join(traj.channels)} {where}, "
            f"label {traj.label})"
        )
    return 0


def cmd_resample(args: argparse.Namespace) -> int:
    """Run ``surgpath data resample``: write a trajectory CSV at another rate.

    The rate and the output are checked before the input is read
    (:func:`surgpath.data.resampling.check_resample_out`); the samples are made by
    :func:`surgpath.data.resampling.resample_trajectory`; a note on stderr says when the
    downsampling loses the tremor band (:func:`surgpath.data.resampling.band_note`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``source`` (the input CSV), ``--rate``, ``--out`` (a
        ``.csv``) and ``--json``.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    SurgpathInputError
        An input, a rate or an output that is refused (see
        :func:`~surgpath.data.resampling.resample_trajectory` and
        :func:`~surgpath.data.resampling.check_resample_out`): one line, nothing written.
    """
    from surgpath.data.resampling import (
        LINEAR_ANTIALIASED_METHOD,
        METHOD,
        RESAMPLED_KIND,
        band_note,
        check_new_rate,
        check_resample_out,
        resample_trajectory,
        resampling_method,
    )
    from surgpath.io_utils import sha256_file
    from surgpath.metrics.tremor import seconds_hint
    from surgpath.trajectory import read_trajectory

    rate = check_new_rate(args.rate)
    check_resample_out(args.out, args.source)
    # gaps are read to be refused with this command's advice (fill or cut them)
    traj = read_trajectory(args.source, allow_nan=True)
    new = resample_trajectory(traj, rate, max_step_s=args.max_step_s)
    method = resampling_method(traj, rate)
    uneven = method != METHOD  # interpolated at the samples' own times
    # below the input's (median) rate the filter removes what is above the new Nyquist
    notes = [n for n in (band_note(traj.rate, rate),) if n]
    if seconds_hint(traj.rate):  # 30 Hz with times in ms reads as 0.03 Hz: 1000x the rows
        notes.append(
            f"the input is sampled at {traj.rate:.3g} Hz{seconds_hint(traj.rate)}: "
            f"{new.n_samples} samples written for {traj.n_samples}"
        )
    meta = {k: v for k, v in new.meta.items() if k != "provenance"}
    provenance: dict[str, Any] = {
        "kind": RESAMPLED_KIND,
        "command": command_line(args),
        "input_file": str(Path(args.source).resolve()),
        "input_sha256": sha256_file(args.source),
        "input_rate": traj.rate,
        "input_samples": traj.n_samples,
        "input_frames": [int(traj.frames[0]), int(traj.frames[-1])],
        "input_first_time": float(traj.times[0]),
        "rate": new.rate,
        "samples": new.n_samples,
        "method": method,
        "max_step_s": args.max_step_s if uneven else None,
        "frames": "renumbered from 0",
        "versions": library_versions(),
    }
    if traj.meta.get("provenance") is not None:  # the input's own, kept apart from this one
        provenance["input_provenance"] = traj.meta["provenance"]
    path = write_trajectory(new.replace(meta=meta), args.out, provenance=provenance)
    for note in notes:
        print(f"surgpath: note: {note}", file=sys.stderr)
    if args.json:
        print_json(
            {
                "in": str(args.source),
                "out": str(path),
                "rate_in": traj.rate,
                "rate": new.rate,
                "n_samples_in": traj.n_samples,
                "n_samples": new.n_samples,
                "channels": list(new.channels),
                "units": new.units,
                "first_time": float(new.times[0]),
                "uneven_times": uneven,
                "notes": notes,
            }
        )
    else:
        how = "; uneven times, interpolated linearly" if uneven else ""
        if method == LINEAR_ANTIALIASED_METHOD:
            how += ", then filtered against aliasing"
        print(
            f"wrote {path} ({traj.n_samples} samples at {traj.rate:g} Hz -> {new.n_samples} "
            f"at {new.rate:g} Hz, {','.join(new.channels)}; frames renumbered from 0{how})"
        )
    return 0


def register(reg: Any) -> None:
    """Add ``data summary``, ``data export`` and ``data resample`` to the CLI.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the commands are added to it.
    """
    p = reg.group_command(
        "data",
        "summary",
        help="count the trials of a data set by label, task and subject",
        description="Load a data set and count its trials; list missing or empty files.",
        epilog=SUMMARY_EPILOG,
    )
    _add_source_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=cmd_summary)

    p = reg.group_command(
        "data",
        "export",
        help="write one trial of a data set as a trajectory CSV",
        description="Write any loaded trial as a trajectory CSV + JSON sidecar.",
        epilog=EXPORT_EPILOG,
    )
    _add_source_options(p)
    p.add_argument("--trial", required=True, help="trial id, e.g. Knot_Tying_B001")
    p.add_argument("--out", required=True, type=Path, help="output .csv")
    p.add_argument(
        "--fill-gaps-s",
        type=float,
        default=None,
        metavar="S",
        help="fill the trial's gaps (rows without a position, e.g. Cataract-LMM frames "
        "where the tool is not visible) of up to S seconds on a straight line and cut those "
        "at its ends, as train and evaluate do (a longer gap is refused); default: export "
        "the gaps as empty cells, which suggest and reference refuse",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing trajectory CSV and its sidecar (never a manifest.csv, "
        "a *.truth.csv, a dataset's synth.json or a video's sidecar)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=cmd_export)

    p = reg.group_command(
        "data",
        "resample",
        help="write a trajectory CSV at another sampling rate",
        description="Resample every channel of a trajectory CSV to HZ; write it and its sidecar.",
        epilog=RESAMPLE_EPILOG,
    )
    p.add_argument("source", type=Path, metavar="IN.csv", help="the trajectory CSV to resample")
    p.add_argument(
        "--rate", required=True, type=float, metavar="HZ", help="the new rate in Hz (1-100000)"
    )
    p.add_argument(
        "--out",
        required=True,
        type=Path,
        metavar="OUT.csv",
        help="output .csv (+ its <stem>.json sidecar); replaces only an earlier output of "
        "this command",
    )
    p.add_argument(
        "--max-step-s",
        type=float,
        metavar="S",
        default=None,
        help="for times that are uneven with no row missing (a video of variable frame "
        "rate tracked by another tool, a logger's jitter): interpolate linearly at the "
        "samples' own times, allowing steps up to S seconds (a longer one is a gap, "
        "refused); below the samples' median rate, onto a finer regular grid first, then "
        "filtered against aliasing as regular times are; the refusal of uneven times says "
        "the file's longest step",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=cmd_resample)
