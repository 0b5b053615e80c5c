"""``surgpath train``, ``surgpath assess`` and ``surgpath export-onnx``: the skill model."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from surgpath.cli.common import (
    add_fill_gaps_option,
    fill_loaded_gaps,
    gap_load_options,
    print_json,
    progress_bar,
    said_with_options,
)
from surgpath.errors import SurgpathInputError

TRAIN_EPILOG = """\
examples:
  surgpath synth trajectories synth/ --n 40
  surgpath train synth/ --out models/fftcnn --protocol louo
  surgpath train ../shared/data/jigsaws --task Knot_Tying --labels grs --protocol louo \\
      --arch fcn --input-scale global --epochs 20 --val-fraction 0 --scale-jitter 0 \\
      --time-stretch 0 --out models/kt_grs --json   # GRS: keep the absolute speed
  surgpath train ../shared/data/jigsaws --task Knot_Tying --labels letter --protocol loso \\
      --arch fcn --seed 1 --out models/kt_judge     # an independent judge
  surgpath train synth/ --members 3 --members-training separate --out models/ens3
                                                    # three networks, as the demo's guide

Every protocol ends with a final fit on all the labelled trials, saved to --out
(model.safetensors + config.json: network, channels, window, normalisation, label map,
training data summary, seed, versions) with the protocol report beside it (report.json).
Labels: `letter` = self-reported E (expert) vs N (novice), intermediates left out;
`grs` = top vs bottom third of each task's GRS scores: with k = round(n/3) of a task's n
scored trials, expert = GRS >= the k-th highest score, novice = GRS <= the k-th lowest, so
every trial tied with the score at a cut is kept on that side and a side can hold more than
a third (JIGSAWS knot tying, n = 36, k = 12: experts GRS >= 18, 15 trials; novices GRS <= 11,
14 trials; 29 kept); the trials between the cuts are left out. Protocols: louo (leave one
user out, the honest one), loso (leave one super-trial out, JIGSAWS), kfold (subject-wise,
--k), none (no cross-validation). Every trial must be at least one window long (checked
before any fold); trials at other rates than the first trial's are resampled to it (a note
says so; the model's training summary records the source rates). --json prints the report
(protocol, folds, overall with trial_accuracy, trial_macro_f1, window_accuracy,
window_macro_f1, roc_auc). A fold whose test trials are all of one class (every LOUO fold
of a surgeon with one label) has `single_class_test` true: its trial_macro_f1 is 1 when
every trial is right, and once one trial is wrong it averages in an F1 of 0 for the class
that was predicted but is absent (kept in the JSON, not comparable with two-class folds),
and the table shows it as n/a*; the overall scores pool all folds and are not affected.
"""

ASSESS_EPILOG = """\
examples:
  surgpath assess models/fftcnn trial.csv
  surgpath assess models/fftcnn trial.csv --json --worst 5

The skill level is the mean expert probability over the trajectory's windows (0 novice .. 1
expert). The least expert windows (non-overlapping, lowest first) show a trainee where
to look. Gap samples (empty cells where `surgpath track` lost a target) are left out, as
the GUI does: windows are cut only inside the stretches without gaps (a stretch shorter
than one window gives none), never across a gap, and their times are the file's own. A
jump of the times by whole sample periods (rows dropped) is a gap too; times off a regular
grid are refused, and so is a trajectory sampled at under half the model's rate (the
model would read motion the resampling made up).
--json prints skill_level, windows (start_s, end_s, expert_probability), least_expert,
gap_samples (how many were left out), runs_used / runs_skipped (stretches without gaps
that gave windows / were too short) and more.
"""

EXPORT_EPILOG = """\
examples:
  surgpath export-onnx models/fftcnn fftcnn.onnx

The ONNX graph takes prepared windows `windows` (batch, channels, window) float32 and
returns `logits` and `expert_probability`. A sidecar beside it (fftcnn.json for
fftcnn.onnx) records the channels, rate, window and normalisation to apply first
(per-window centring, then either each trial's own RMS spread or, for `--input-scale
global` models, the stored per-channel `channel_scale`). Only an earlier export is
replaced: an existing OUT that is not an ONNX model, or a file at the sidecar's name that is
not an export's sidecar (a model's config.json, a trajectory's sidecar), is refused, and the
two files are written together or not at all.
"""


def register(reg: Any) -> None:
    """Add ``train``, ``assess`` and ``export-onnx``: train, apply and export a skill model.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the commands are added to it.
    """
    p = reg.command(
        "train",
        help="train a skill model (expert vs novice) and cross-validate it",
        epilog=TRAIN_EPILOG,
    )
    p.add_argument("data", type=Path, help="data folder (JIGSAWS, Cataract-LMM, CSV dataset)")
    p.add_argument("--out", type=Path, required=True, help="model folder to write")
    p.add_argument("--format", default=None, help="data format (default: detected)")
    p.add_argument("--task", action="append", metavar="TASK", help="keep only this task")
    add_fill_gaps_option(p)
    p.add_argument(
        "--labels",
        choices=("letter", "grs"),
        default="letter",
        help="labelling (letter; grs: top and bottom third of each task, ties at a cut kept)",
    )
    p.add_argument("--arch", choices=("fftcnn", "fcn"), default="fftcnn", help="network (fftcnn)")
    p.add_argument(
        "--protocol",
        choices=("louo", "loso", "kfold", "none"),
        default="louo",
        help="cross-validation protocol (louo)",
    )
    p.add_argument("--k", type=int, default=5, help="folds of kfold (5)")
    p.add_argument("--epochs", type=int, default=None, help="maximum epochs (30)")
    p.add_argument("--window", type=int, default=None, help="window length in samples (128)")
    p.add_argument(
        "--input-scale",
        choices=("trial", "global"),
        default=None,
        help="trial: each trial divided by its own spread (default); global: one scale per "
        "channel fitted on the training trials and saved with the model (keeps speed and "
        "economy of motion, what GRS rewards)",
    )
    p.add_argument(
        "--members",
        type=int,
        default=None,
        metavar="N",
        help="networks in one model, an ensemble whose logits are averaged (1); each member "
        "has its own initialisation, dropout and loss",
    )
    p.add_argument(
        "--members-training",
        choices=("joint", "separate"),
        default=None,
        help="joint: the members side by side on the same batches, one early stop (default); "
        "separate: each on its own with seed SEED+i (own validation surgeons and early "
        "stop), as the demo's guide",
    )
    p.add_argument(
        "--val-fraction",
        type=float,
        default=None,
        help="share of training subjects held out for early stopping (0.2; 0: run all epochs)",
    )
    p.add_argument(
        "--scale-jitter",
        type=float,
        default=None,
        help="amplitude jitter of training windows, exp(U(-s, s)) (0.3; 0 disables)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument(
        "--noise-std",
        type=float,
        default=None,
        help="white-noise augmentation, normalised units (robust features for `suggest`)",
    )
    p.add_argument(
        "--smooth-prob", type=float, default=None, help="probability of low-pass augmentation"
    )
    p.add_argument(
        "--time-stretch",
        type=float,
        default=None,
        help="max relative time stretch of training windows (0.25; 0 disables): a surgeon's "
        "own tremor frequency and tempo stop identifying them",
    )
    p.add_argument(
        "--flip-axes",
        type=float,
        default=None,
        help="probability of mirroring each axis of a training window (0.5)",
    )
    p.add_argument(
        "--objective",
        choices=("window", "trial"),
        default=None,
        help="window: every window carries its trial's label (default); trial: train the "
        "trial's mean window probability itself (multiple-instance bags of windows)",
    )
    p.add_argument(
        "--bag-windows",
        type=int,
        default=None,
        help="windows per trial in a bag (--objective trial; default 32)",
    )
    p.add_argument(
        "--completion-time",
        action="store_const",
        const=True,
        default=None,
        help="also fit a logistic regression on the trial's log duration and add its log-odds "
        "to the network's in every trial verdict (windows stay the network's alone); on "
        "synthetic and JIGSAWS GRS data the duration alone beats the networks",
    )
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.set_defaults(func=cmd_train)

    p = reg.command(
        "assess", help="skill level of a trajectory, and where it looks least expert",
        epilog=ASSESS_EPILOG,
    )  # fmt: skip
    p.add_argument("model", type=Path, help="model folder (from `surgpath train`)")
    p.add_argument("trajectory", type=Path, help="trajectory CSV")
    p.add_argument("--worst", type=int, default=3, help="how many least expert windows (3)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_assess)

    p = reg.command(
        "export-onnx", help="export a skill model to ONNX", epilog=EXPORT_EPILOG
    )  # fmt: skip
    p.add_argument("model", type=Path, help="model folder")
    p.add_argument("out", type=Path, help="output .onnx file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_export)


NET_OPTIONS = ("window", "input_scale", "members")
TRAIN_OPTIONS = (
    "epochs",
    "noise_std",
    "smooth_prob",
    "time_stretch",
    "val_fraction",
    "scale_jitter",
    "flip_axes",
    "objective",
    "bag_windows",
    "members_training",
    "completion_time",
)


def _train_configs(args: argparse.Namespace) -> tuple[Any, Any]:
    from surgpath.skill.config import TrainConfig, default_net_config

    def given(names: tuple[str, ...]) -> dict[str, Any]:
        return {n: getattr(args, n) for n in names if getattr(args, n) is not None}

    try:
        return (
            default_net_config(args.arch, **given(NET_OPTIONS)),
            TrainConfig(**given(TRAIN_OPTIONS)),
        )
    except SurgpathInputError as err:  # the library names the field: say the option given
        names = [*given(NET_OPTIONS), *given(TRAIN_OPTIONS)]
        raise said_with_options(err, {n: "--" + n.replace("_", "-") for n in names}) from None


def cmd_train(args: argparse.Namespace) -> int:
    """Run ``surgpath train``: cross-validate a skill model, then fit it on every trial.

    The model folder is checked before any training; the final fit is saved there with the
    protocol's report (``report.json``), and the report, with the baselines, is printed.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``data``, ``--out``, ``--format``, ``--task``, ``--labels``,
        ``--arch``, ``--protocol``, ``--k``, ``--seed``, the network and training options
        (None where not given: the defaults apply) and ``--json``.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    SurgpathInputError
        When ``--seed`` is negative, ``--k`` is below 2, an augmentation number is out of
        range, the data holds no trials, the labelling leaves fewer than two trials or a
        single class, or the training diverges (nothing is saved: an earlier model stays).
    """
    from surgpath.data import load_dataset
    from surgpath.data.labels import binary_labels
    from surgpath.data.synthetic import check_seed
    from surgpath.io_utils import library_versions
    from surgpath.skill.store import check_replaceable_model, save_model
    from surgpath.skill.train import run_protocol, source_rates, train_model

    check_replaceable_model(args.out)  # before the training, not after it
    check_seed(args.seed, "--seed")
    net, tc = _train_configs(args)
    if args.k < 2:
        raise SurgpathInputError(f"--k must be at least 2, got {args.k}")
    tasks = [t.strip() for item in args.task or [] for t in item.split(",") if t.strip()]
    t0 = time.perf_counter()
    with progress_bar("loading") as cb:
        trajs = load_dataset(
            args.data,
            format=args.format,
            tasks=tasks or None,
            progress=cb,
            **gap_load_options(args),
        )
    trajs = fill_loaded_gaps(trajs, args)
    if not trajs:
        raise SurgpathInputError("no trials found", path=args.data)
    kept, y = binary_labels(trajs, scheme=args.labels)
    if len(kept) < 2 or len(set(y.tolist())) < 2:
        raise SurgpathInputError(
            f"{len(kept)} trials with {args.labels} labels: need experts and novices",
            path=args.data,
        )
    rates = source_rates(kept)
    if len(rates) > 1:
        sys.stderr.write(
            f"note: the trials have {len(rates)} sampling rates "
            f"({', '.join(f'{r:g}' for r in rates)} Hz); all are resampled to "
            f"{kept[0].rate:g} Hz, the first trial's (recorded in the model's training summary)\n"
        )
    with progress_bar(f"{args.protocol} {args.arch}") as cb:
        rep = run_protocol(
            kept, y, args.protocol, config=net, seed=args.seed, train_config=tc, k=args.k,
            progress=cb,
        )  # fmt: skip
    from surgpath.data.gaps import gap_samples_filled
    from surgpath.skill.baseline import named_baselines

    baselines = named_baselines(kept, y, args.protocol, k=args.k, seed=args.seed)
    with progress_bar("final fit") as cb:
        model = train_model(
            kept, y, config=net, seed=args.seed, train_config=tc, progress=cb,
            meta={"labels": args.labels, "data_source": str(args.data), "tasks": tasks},
        )  # fmt: skip
    rep.update(
        {
            "command": "surgpath train",
            "data": str(args.data),
            "labels": args.labels,
            "arch": args.arch,
            "tasks": sorted({t.task for t in kept}),
            "n_trials": len(kept),
            "source_rates": rates,
            "fill_gaps_s": args.fill_gaps_s,
            "gap_samples_filled": gap_samples_filled(kept),
            "model_rate": model.rate,
            "baselines": baselines,
            "by_class": {"novice": int((y == 0).sum()), "expert": int((y == 1).sum())},
            "network": model.config.to_dict(),
            "train_config": tc.to_dict(),
            "n_parameters": model.network.n_parameters(),
            "model_dir": str(args.out),
            "library_versions": library_versions(),
            "total_seconds": round(time.perf_counter() - t0, 3),
        }
    )
    save_model(model, args.out, report=rep)
    if args.json:
        print_json(rep)
    else:
        _print_report(rep)
    return 0


def _fmt(v: Any) -> str:
    return "  n/a" if v is None else f"{v:5.3f}"


def _print_report(rep: dict[str, Any]) -> None:
    out = sys.stdout
    out.write(
        f"{rep['arch']} on {rep['n_trials']} trials ({rep['labels']} labels: "
        f"{rep['by_class']['expert']} expert, {rep['by_class']['novice']} novice), "
        f"protocol {rep['protocol']}\n"
    )
    if rep["train_config"].get("completion_time"):
        out.write("trial verdicts: the windows' mean probability with the completion time added\n")
    if rep["folds"]:
        out.write(f"{'fold':<14} {'trial acc':>9} {'trial F1':>9} {'win acc':>8} {'AUC':>6}\n")
        one_class = False
        for f in rep["folds"]:
            if "skipped" in f:
                out.write(f"{f['name']:<14} skipped: {f['skipped']}\n")
                continue
            f1 = _fmt(f["trial_macro_f1"])
            if f.get("single_class_test"):
                f1, one_class = "n/a*", True
            out.write(
                f"{f['name']:<14} {_fmt(f['trial_accuracy']):>9} {f1:>9} "
                f"{_fmt(f['window_accuracy']):>8} {_fmt(f['roc_auc']):>6}\n"
            )
        if one_class:
            out.write(
                "* test trials of one class only: macro-F1 would average in 0 for the absent "
                "class (meaningless; the JSON keeps it); see the accuracy\n"
            )
    o = rep["overall"]
    if o:
        out.write(
            f"overall: trial accuracy {_fmt(o['trial_accuracy'])}, trial macro-F1 "
            f"{_fmt(o['trial_macro_f1'])}, window accuracy {_fmt(o['window_accuracy'])}, "
            f"window macro-F1 {_fmt(o['window_macro_f1'])}, ROC-AUC {_fmt(o['roc_auc'])}\n"
        )
    from surgpath.skill.baseline import BASELINE_NAMES

    for key, b in rep.get("baselines", {}).items():
        what = BASELINE_NAMES.get(key, key)
        if "error" in b:
            out.write(f"baseline, {what}: not computed ({b['error']})\n")
            continue
        out.write(
            f"baseline, {what} (logistic regression, same splits): trial accuracy "
            f"{_fmt(b['trial_accuracy'])}, trial macro-F1 {_fmt(b['trial_macro_f1'])}, "
            f"ROC-AUC {_fmt(b['roc_auc'])}\n"
        )
    out.write(f"model (final fit on all trials) saved to {rep['model_dir']}\n")


def cmd_assess(args: argparse.Namespace) -> int:
    """Run ``surgpath assess``: a trajectory's skill level and its least expert windows.

    Gap samples (empty cells) are allowed in the trajectory and left out of the windows.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``model`` (folder), ``trajectory`` (CSV), ``--worst`` (how
        many least expert windows to list) and ``--json``.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    SurgpathInputError
        When ``--worst`` is negative, or the model or trajectory cannot be read or
        assessed (for a file that is not a ``.csv`` the message says how to export one).
    """
    from surgpath.skill.store import load_model
    from surgpath.trajectory import read_trajectory

    if args.worst < 0:
        raise SurgpathInputError(f"--worst must be >= 0, got {args.worst}")
    model = load_model(args.model)
    _note_unchecked(args.model)
    try:
        traj = read_trajectory(args.trajectory, allow_nan=True)
    except SurgpathInputError as err:
        if args.trajectory.suffix.lower() == ".csv":
            raise
        raise SurgpathInputError(
            f"{err.message} (not a trajectory CSV: convert a data set's raw files first, "
            f"e.g. `surgpath data export DATASET --trial ID --out trial.csv`)",
            path=err.path,
            line=err.line,
        ) from None
    from surgpath.skill.store import JUDGE_INPUT

    spec = model.meta.get(JUDGE_INPUT)
    if isinstance(spec, dict) and spec.get("kind") not in (None, "position"):
        traj = _judge_reading(traj, spec, args.trajectory)
    try:
        res = model.assess(traj, n_worst=args.worst)
    except SurgpathInputError as err:
        if err.path is None:
            raise SurgpathInputError(err.message, path=args.trajectory) from None
        raise
    res["model"] = str(args.model)
    res["trajectory"] = str(args.trajectory)
    from surgpath.skill.assess import upsampled_band_note

    band = model.rate and upsampled_band_note(
        "the trajectory",
        traj.rate,
        float(model.rate),
        "which the model reads: its verdict is not that of a path recorded at the model's rate",
    )
    if band:
        sys.stderr.write(f"note: {band}\n")
    if args.json:
        print_json(res)
        return 0
    out = sys.stdout
    out.write(
        f"skill level {res['skill_level']:.3f} ({res['label']}) over {res['n_windows']} windows "
        f"of {res['window_s']:.2f} s\n"
    )
    if res["completion_time_probability"] is not None:
        out.write(
            f"(the windows alone {res['window_skill_level']:.3f}, the completion time "
            f"{traj.duration:.1f} s alone {res['completion_time_probability']:.3f}; their "
            f"log-odds added)\n"
        )
    if res["gap_samples"]:
        skipped = (
            f", {res['runs_skipped']} shorter than a window skipped" if res["runs_skipped"] else ""
        )
        out.write(
            f"({res['gap_samples']} gap samples, where the tracking was lost, left out; "
            f"windows cut within {res['runs_used']} stretches without gaps{skipped})\n"
        )
    if res["least_expert"]:
        out.write("least expert windows:\n")
        for w in res["least_expert"]:
            out.write(
                f"  {w['start_s']:8.2f} - {w['end_s']:8.2f} s  "
                f"expert probability {w['expert_probability']:.3f}\n"
            )
    return 0


def _judge_reading(traj: Any, spec: dict[str, Any], path: Path) -> Any:
    """What a judge of velocities reads of ``traj``: the velocities of its positions, taken
    as it was trained (:func:`surgpath.transfer.judge.judge_input`), not a file's own
    ``vx, vy`` columns (a tracked path's are smoothed: another input than the judge's)."""
    from surgpath.transfer.judge import judge_input

    pos = [str(c) for c in spec.get("position_channels", [])]
    if (
        any(c in traj.channels for c in pos)
        and not np.isfinite(traj.select([c for c in pos if c in traj.channels]).data).all()
    ):
        raise SurgpathInputError(
            f"this judge reads the velocities of {', '.join(pos)}, which gaps (empty cells) "
            "break: fill them first (`surgpath data export FILE --allow-nan --trial ID "
            "--fill-gaps-s S --out FILLED.csv`)",
            path=path,
        )
    try:
        return judge_input(traj, str(spec["kind"]), pos)
    except SurgpathInputError as err:
        raise SurgpathInputError(err.message, path=path) from None


def cmd_export(args: argparse.Namespace) -> int:
    """Run ``surgpath export-onnx``: write a skill model as an ONNX graph and its sidecar.

    Both targets are checked before the model is loaded, so nothing is written over a
    file that is not an earlier export.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``model`` (folder), ``out`` (the ``.onnx`` file) and
        ``--json``.

    Returns
    -------
    int
        The exit code, 0.
    """
    from surgpath.io_utils import check_output_path
    from surgpath.skill.onnx_export import check_export_targets, export_onnx
    from surgpath.skill.store import load_model

    check_output_path(args.out)
    _, side_path = check_export_targets(args.out)  # before any work, and nothing written over
    model = load_model(args.model)
    _note_unchecked(args.model)
    side = export_onnx(model, args.out)
    if args.json:
        print_json({"out": str(args.out), "sidecar": str(side_path), **side})
    else:
        sys.stdout.write(f"wrote {args.out} (+ {side_path.name})\n")
    return 0


def _note_unchecked(folder: Path) -> None:
    """A note on stderr for a model folder saved before config.json had its hash."""
    from surgpath.skill.store import config_is_unchecked

    if config_is_unchecked(folder):
        sys.stderr.write(
            f"note: {folder}/config.json was saved by an older surgpath (no config_sha256): "
            f"an edit of its channels, rate, stride or normalisation cannot be detected\n"
        )
