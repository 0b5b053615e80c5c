"""``surgpath suggest`` and ``surgpath evaluate``: path construction and its honest evaluation."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from surgpath.cli import Registry
from surgpath.cli.common import (
    CONSTRUCTION_OPTIONS,
    add_fill_gaps_option,
    add_teacher_arguments,
    command_line,
    experiment_lines,
    fill_loaded_gaps,
    gap_load_options,
    note_slow_experts,
    print_json,
    progress_bar,
    said_with_options,
)
from surgpath.errors import SurgpathInputError
from surgpath.io_utils import json_finite

SUGGEST_EPILOG = """\
how it works (DESIGN.md §4): P starts at the novice path N; Adam minimises
  a * L_decision(P, N) + b * L_skill(E, P)
over a smooth parameterisation (attenuation of the novice's own bands above 0.5 Hz, in
[0, 1], plus a capped correction below 0.5 Hz), never per-sample values, so the result
cannot be an adversarial jitter. A guide of several networks (surgpath train --members 3,
as the demo's) gives steadier suggestions than one network, whose suggestion depends on its
training seed; a construction then takes about twice one network's time.
b/a (--ratio) sets how much the AI intervenes; with
--training-hours it follows the trainee's training time (b/a = 1 at 10 h, 5 at 100 h).
Every improvement is reported three ways: by the guide model, by independent --judge
models (repeat --judge for several; the first is the primary one) and by the model-free
indicators, with the intent deviation and two controls per judge: a same-size random
change, and the novice low-passed to the same tremor reduction (a plain filter).
Priors of expert motion are options, off by default: --evenness-weight (an even speed; it
targets SPARC and idle time), --reversal-weight (fewer turns back; it targets
back-and-forth, whose reduction is also reported at two and four times the indicator's
chord; with --reversal-to-expert only down to the expert's turning back per unit path),
--backtrack-weight (no going back). A prior's indicators are then no longer
independent evidence, and measured, the judges rated the suggestions lower with them.
The suggestion travels no further than the novice on purpose (--length-budget, the economy
bound; --economy-weight asks for a shorter path). --warp --intent route also re-times the
path along the novice's own route: --budget then holds the distance to the re-timed novice,
and the deviation is reported both at the same time and off the route.
The suggestion is held to the experts' speed and acceleration range (each arm to its own
for a two-arm path) and to the pupil (or the novice's workspace box); the `plausibility`
line says on what share of samples the trainee and the suggestion leave it.
Paths at another rate than the guide's (a trainee tracked in a 25 fps video, a model
trained at 30 Hz) are resampled to it, not from under half of it; the suggestion is
written at the novice's own times and frames, and its sidecar records both rates.

examples:
  surgpath suggest models/guide --novice N.csv --expert E.csv --out P.csv
  surgpath suggest models/guide --novice N.csv --expert E.csv --warp --intent route \\
      --judge models/judge --out P.csv --json
  surgpath suggest models/guide --novice N.csv --expert E.csv --reversal-weight 1 \\
      --judge models/judge --judge models/judge_velocity --out P.csv
  surgpath suggest models/guide --novice N.csv --expert E1.csv --expert E2.csv \\
      --judge models/judge --ratio 100 --out P.csv --json
  surgpath suggest models/guide --novice N.csv --expert E.csv --training-hours 3 --out P.csv
  surgpath reference models/guide --expert E1.csv --expert E2.csv --out refs/experts
  surgpath suggest models/guide --novice N.csv --reference refs/experts --out P.csv
  surgpath suggest models/guide --novice N.csv --expert E.csv --judge models/judge \\
      --out P.csv --report P.html     # a self-contained page for the trainee
  surgpath suggest models/guide --novice N.csv --expert E.csv --judge models/judge \\
      --judge models/judge_velocity --out P.csv
"""

EVALUATE_EPILOG = """\
experiments (the paper's Results, measured by the guide, the judge and the indicators):
  (a) b/a sweep (--ratios, default 1.5,5,100) on the least skilled novice, best expert
  (b) a less and a more expert reference at b/a = 5 (the better teacher helps more)
  (c) up to four trials of the best expert's surgeon, each transferred to the novice
  (d) give a JIGSAWS folder as DATA for the same on JIGSAWS
"least skilled" ranks the trials by their sidecar's skill (a synthetic set's is the
surgeon's, the same for all of one surgeon's trials), else score; of tied trials the first
listed in the data set is taken (the demo's novice, S04_T01); the best expert is the same
rule reversed. The chosen trials and why are printed and kept in results.json (trial_choice).
Writes REPORT_DIR/table.csv, table.md, results.json, report.html, figures/*.png,
paths/*.csv. REPORT_DIR must be new, empty or an earlier evaluate output, which is
replaced whole.

examples:
  surgpath evaluate models/guide data/synth --judge models/judge --out out/eval
  surgpath evaluate models/guide data/synth --judge models/judge \\
      --judge models/judge_velocity --out out/eval
  surgpath evaluate models/jig data/jigsaws --format jigsaws --task Knot_Tying \\
      --judge models/jig_judge --ratios 1.5,5 --out out/eval_jigsaws
"""


TRAIN_JUDGE_EPILOG = """\
a judge scores suggestions and never takes part in their construction (DESIGN.md §5):
train it on surgeons NOT involved in the transfer, with another architecture (fcn) and seed
than the guide. --input velocity derives vx, vy[, vz] from the positions (numpy.gradient,
as the indicators do) before windowing, so tremor-sized motion is visible to it; position
judges are nearly blind to tens of microns. The model folder records the input transform.

examples:
  surgpath synth trajectories data/cohort --n 96 --seed 101
  surgpath train-judge data/cohort --input velocity --out models/judge_velocity
  surgpath train-judge data/jigsaws --format jigsaws --task Knot_Tying --input position \\
      --exclude-subject E,G --out models/jig_judge   # not the novice's nor the expert's surgeon
  surgpath suggest models/guide --novice N.csv --expert E.csv --judge models/judge \\
      --judge models/judge_velocity --out P.csv
"""


def register(reg: Registry) -> None:
    """Add ``surgpath suggest``, ``surgpath evaluate`` and ``surgpath train-judge``.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the commands are added to it.
    """
    p = reg.command(
        "suggest",
        help="suggest an expert-like path for a novice trajectory (path construction)",
        epilog=SUGGEST_EPILOG,
    )
    p.add_argument("model", metavar="MODEL_DIR", help="the guide skill model folder")
    p.add_argument("--novice", required=True, metavar="N.csv", help="trainee trajectory CSV")
    add_teacher_arguments(p)
    p.add_argument(
        "--judge",
        action="append",
        metavar="JUDGE_DIR",
        help="independent judge model folder (repeat for several; the first is the primary)",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument("--ratio", type=float, help="b/a (default 5)")
    g.add_argument("--training-hours", type=float, help="b/a from the trainee's training time")
    p.add_argument("--steps", type=int, default=300, help="max Adam steps, >= 1 (default 300)")
    p.add_argument("--lr", type=float, default=0.05, help="Adam learning rate (default 0.05)")
    p.add_argument("--decision", choices=("point", "feature", "both"), default="point")
    p.add_argument("--skill", choices=("both", "gram", "mmd"), default="both")
    p.add_argument("--seed", type=int, default=0, help="seed of window offsets and controls")
    p.add_argument(
        "--warp",
        action="store_true",
        help="also retime the slow part of the path (smooth monotone time warp, same route)",
    )
    p.add_argument(
        "--intent",
        choices=("time", "route"),
        default="time",
        help="what --budget holds: the same-time deviation, or (with --warp) the deviation "
        "from the novice's route, the re-timing costed apart (default time)",
    )
    p.add_argument(
        "--budget",
        type=float,
        default=0.03,
        help="intent budget: mean deviation as a fraction of the length scale (default "
        "0.03; 0 = off: no bound, b/a alone sets the size of the change)",
    )
    p.add_argument(
        "--evenness-weight",
        type=float,
        help="weight of the even-speed prior (it targets SPARC and idle time; default 0 = off)",
    )
    p.add_argument(
        "--backtrack-weight",
        type=float,
        help="weight of the no-going-back prior (it targets back-and-forth; default: "
        "ConstructionConfig's, 0 = off)",
    )
    p.add_argument(
        "--length-budget",
        type=float,
        help="economy bound: the suggestion's voluntary path at most this multiple of the "
        "novice's (default: ConstructionConfig's, 1.0; 0 = off)",
    )
    p.add_argument(
        "--economy-weight",
        type=float,
        help="weight of the shorter-path prior (it targets path length; default 0 = off)",
    )
    p.add_argument(
        "--reversal-weight",
        type=float,
        help="weight of the fewer-turns-back prior (it targets back-and-forth; default 0 = off; "
        "1 takes it down by about 40 %% on a synthetic capsulorhexis)",
    )
    p.add_argument(
        "--reversal-to-expert",
        action="store_true",
        help="make the reversal prior ask only for the expert's turning back per unit path "
        "(a hinge at the --expert paths' level; nothing when the novice turns back no more "
        "than they do); needs --reversal-weight",
    )
    p.add_argument("--out", required=True, metavar="P.csv", help="suggested path CSV")
    p.add_argument(
        "--report",
        metavar="R.html",
        help="also write a self-contained HTML report of this suggestion (for the trainee)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run_suggest)

    e = reg.command(
        "evaluate",
        help="the paper's experiments: tables and figures, judged honestly",
        epilog=EVALUATE_EPILOG,
    )
    e.add_argument("model", metavar="MODEL_DIR", help="the guide skill model folder")
    e.add_argument("data", metavar="DATA", help="dataset folder (synthetic, CSV, JIGSAWS, ...)")
    e.add_argument(
        "--judge",
        required=True,
        action="append",
        metavar="JUDGE_DIR",
        help="judge model folder (repeat for several; the first is the primary)",
    )
    e.add_argument("--format", choices=("jigsaws", "cataract-lmm", "csv"), help="data format")
    e.add_argument("--task", help="keep only this task (e.g. Knot_Tying)")
    add_fill_gaps_option(e)
    e.add_argument("--ratios", default="1.5,5,100", help="b/a values of experiment (a)")
    e.add_argument(
        "--steps", type=int, default=300, help="max Adam steps per construction, >= 1 (default 300)"
    )
    e.add_argument("--seed", type=int, default=0)
    e.add_argument(
        "--seed-repeats",
        type=int,
        default=0,
        metavar="K",
        help="construct experiment (a) at b/a 5 and 100 K more times with other seeds and "
        "report the judge's spread (default 0)",
    )
    e.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="processes the constructions run in (default: 2 on two cores or more, else 1; "
        "the results do not depend on it)",
    )
    e.add_argument("--out", required=True, metavar="REPORT_DIR", help="output folder")
    e.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    e.set_defaults(func=run_evaluate)

    j = reg.command(
        "train-judge",
        help="train an independent judge (position or velocity input) on its own cohort",
        epilog=TRAIN_JUDGE_EPILOG,
    )
    j.add_argument("data", metavar="DATA", help="the judge's cohort (dataset folder, JIGSAWS, ...)")
    j.add_argument("--out", required=True, metavar="JUDGE_DIR", help="judge model folder")
    j.add_argument(
        "--input",
        choices=("velocity", "position", "position+velocity"),
        default="velocity",
        help="what the network reads (default velocity)",
    )
    j.add_argument("--format", choices=("jigsaws", "cataract-lmm", "csv"), help="data format")
    j.add_argument("--task", help="keep only this task (e.g. Knot_Tying)")
    add_fill_gaps_option(j)
    j.add_argument(
        "--exclude-subject",
        action="append",
        default=[],
        metavar="SUBJECT",
        help="leave this subject's trials out (repeat, or comma-separate): the surgeons whose "
        "trials will be transferred, when the judge's cohort is the same data set",
    )
    j.add_argument("--arch", choices=("fcn", "fftcnn"), default="fcn", help="default fcn")
    j.add_argument("--seed", type=int, default=1, help="training seed (default 1)")
    j.add_argument("--epochs", type=int, default=60, help="maximum epochs (default 60)")
    j.add_argument(
        "--members",
        type=int,
        default=3,
        help="networks trained side by side and averaged (default 3, as the demo's judges: "
        "one network's verdict can depend on its training seed)",
    )
    j.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    j.set_defaults(func=run_train_judge)


# under a table of back-and-forth counts of a novice and its suggestion
BACK_AND_FORTH_FOOTNOTE = (
    "* both paths at the novice's chord; `surgpath metrics` counts each at its own chord"
)


def _check_steps(steps: int) -> None:
    """``--steps`` of a construction: at least one Adam step (0 would return the novice)."""
    if steps < 1:
        raise SurgpathInputError(f"--steps must be at least 1, got {steps}")


def _check_seed(seed: int) -> int:
    """``--seed``: a non-negative integer (NumPy's generators take no other)."""
    from surgpath.data.synthetic import check_seed

    return check_seed(seed, "--seed")


def _parse_ratios(text: str) -> tuple[float, ...]:
    """``--ratios``: comma-separated finite numbers >= 0, none of them empty."""
    parts = [r.strip() for r in text.split(",")]
    if not text.strip() or any(not r for r in parts):
        raise SurgpathInputError(
            f"--ratios must be comma-separated numbers (b/a), none of them empty, got {text!r}"
        )
    try:
        ratios = tuple(float(r) for r in parts)
    except ValueError:
        raise SurgpathInputError(f"--ratios must be numbers, got {text!r}") from None
    if any(not (r >= 0 and math.isfinite(r)) for r in ratios):
        raise SurgpathInputError(f"--ratios must be non-negative numbers, got {text!r}")
    return ratios


def _load_judges(folders: list[str]) -> dict[str, Any]:
    """``{name: JudgeModel}`` of judge folders, names unique (primary first)."""
    from surgpath.transfer.judge import load_judge

    out: dict[str, Any] = {}
    for i, f in enumerate(folders):
        j = load_judge(f)
        name = "judge" if i == 0 else j.name
        while name in out:
            name = f"{name}_{i}"
        j.name = name
        out[name] = j
    return out


def _threads() -> None:
    import torch

    torch.set_num_threads(1)  # small networks: one thread is fastest and robust to load


def _suggest_config(args: argparse.Namespace, ratio: float) -> Any:
    """The construction ``suggest`` runs, from its options."""
    from surgpath.transfer.construct import ConstructionConfig

    return ConstructionConfig(
        ratio=ratio,
        steps=args.steps,
        lr=args.lr,
        decision=args.decision,
        skill=args.skill,
        seed=args.seed,
        warp=args.warp,
        intent=args.intent,
        deviation_budget=args.budget,
        reversal_to_expert=args.reversal_to_expert,
        **{
            k: v
            for k, v in (
                ("evenness_weight", args.evenness_weight),
                ("backtrack_weight", args.backtrack_weight),
                ("length_budget", args.length_budget),
                ("economy_weight", args.economy_weight),
                ("reversal_weight", args.reversal_weight),
            )
            if v is not None
        },
    )


def run_suggest(args: argparse.Namespace) -> int:
    """Build the reference, construct the suggestion, judge it, write it.

    The outputs are checked before any work (never over an input, a model folder or a
    file that is not an earlier suggestion); the HTML report, when asked for, is written
    before the suggested path, so a failing report leaves an earlier ``--out`` as it was.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``model`` (the guide), ``--novice``, ``--expert`` or
        ``--reference``, ``--judge`` (repeatable; the first is the primary), ``--ratio`` or
        ``--training-hours``, the construction options (``--steps``, ``--lr``,
        ``--decision``, ``--skill``, ``--seed``, ``--warp``, ``--intent``, ``--budget`` and
        the prior weights), ``--out`` (a ``.csv``), ``--report`` (an ``.html``) and
        ``--json``.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    SurgpathInputError
        When ``--out`` or ``--report`` has the wrong suffix or may not be written,
        ``--steps`` is below 1, ``--seed`` is negative, ``--lr`` is not a finite number > 0
        or ``--ratio`` is not a number from 0 to
        :data:`~surgpath.transfer.construct.MAX_RATIO`.
    """
    _threads()
    from surgpath.io_utils import library_versions
    from surgpath.report.suggestion_sections import plausibility_summary, weak_pull_note
    from surgpath.skill.assess import upsampled_band_note
    from surgpath.skill.store import load_model
    from surgpath.trajectory import read_trajectory, write_trajectory
    from surgpath.transfer.construct import DEAD_ZONE_REDUCTION, MAX_RATIO
    from surgpath.transfer.guide import as_guide
    from surgpath.transfer.honesty import evaluate_suggestion
    from surgpath.transfer.schedule import ratio_from_training_hours
    from surgpath.transfer.suggest import suggest

    if not str(args.out).lower().endswith(".csv"):
        raise SurgpathInputError("--out must be a .csv file", path=args.out)
    if args.report and not str(args.report).lower().endswith((".html", ".htm")):
        raise SurgpathInputError("--report must be an .html file", path=args.report)
    from surgpath.transfer.suggestion_files import SUGGESTION_KIND, check_suggestion_out

    _check_steps(args.steps)
    _check_seed(args.seed)
    if not (math.isfinite(args.lr) and args.lr > 0):
        raise SurgpathInputError(
            f"--lr (the Adam learning rate) must be a finite number > 0, got {args.lr}"
        )
    if args.ratio is not None and not (math.isfinite(args.ratio) and 0 <= args.ratio <= MAX_RATIO):
        raise SurgpathInputError(
            f"--ratio (b/a) must be a number from 0 to {MAX_RATIO:g} (the paper's largest is "
            f"100), got {args.ratio}"
        )
    # before the construction, not after it: never over an input, a dataset's trial or a
    # file that is not an earlier suggestion
    experts_in = [(e, "an expert") for e in args.expert or []]
    check_suggestion_out(
        args.out,
        [(args.novice, "the novice"), *experts_in],
        folders=[
            *([(args.reference, "the expert reference")] if args.reference else []),
            (args.model, "the guide model"),
            *((j, "a judge model") for j in args.judge or []),
        ],
        report=args.report,
    )
    t0 = time.perf_counter()
    guide = as_guide(load_model(args.model))
    guide.source = str(args.model)  # named in an error about its features
    judges = _load_judges(args.judge or [])
    novice = read_trajectory(args.novice)
    from surgpath.transfer.judge import check_judge_reads

    for j, folder in zip(judges.values(), args.judge or [], strict=True):
        check_judge_reads(j, novice, folder, "the novice")  # before the construction
    if args.reference:
        from surgpath.transfer.reference import ExpertReference

        experts: Any = ExpertReference.load(args.reference)
    else:
        experts = [read_trajectory(e) for e in args.expert]
    ratio = (
        ratio_from_training_hours(args.training_hours)
        if args.training_hours is not None
        else (5.0 if args.ratio is None else args.ratio)
    )
    try:
        cfg = _suggest_config(args, ratio)
    except SurgpathInputError as err:  # the library names its fields: say the options
        raise said_with_options(err, CONSTRUCTION_OPTIONS) from None
    with progress_bar("constructing path") as bar:
        res = suggest(guide, novice, experts, ratio, progress=bar, config=cfg)
    rates = res.resampled
    band = rates and upsampled_band_note(
        "the novice",
        rates["novice_rate_hz"],
        rates["model_rate_hz"],
        "which the guide reads (the suggestion cannot take out a tremor there)",
    )
    if band:
        sys.stderr.write(f"note: {band}\n")
    if not args.reference:
        note_slow_experts(experts, guide.rate)
    ev = evaluate_suggestion(
        guide,
        judges or None,
        novice,
        res.path,
        seed=args.seed,
        warp=res.warp,
        band_edges=cfg.band_edges,
        warp_cutoff_hz=cfg.warp_cutoff_hz,
    )
    seconds = time.perf_counter() - t0
    prov = {
        "kind": SUGGESTION_KIND,
        **res.provenance(),
        "command": command_line(args),
        "guide_model": str(Path(args.model).resolve()),
        "judge_model": str(Path(args.judge[0]).resolve()) if args.judge else None,
        "judge_models": {
            n: str(Path(f).resolve()) for n, f in zip(judges, args.judge or [], strict=True)
        },
        "novice_file": str(Path(args.novice).resolve()),
        "expert_files": [str(Path(e).resolve()) for e in args.expert or []],
        "expert_reference": str(Path(args.reference).resolve()) if args.reference else None,
        "experts": experts.experts if args.reference else [e.trial_id for e in experts],
        "training_hours": args.training_hours,
        "evaluation": json_finite(ev),
        "versions": library_versions(),
    }
    if args.report:  # first: a report that fails leaves an earlier --out file as it was
        from surgpath.report.suggestion import build_suggestion_report

        build_suggestion_report(
            args.report, novice, res.path, json_finite(ev), prov,
            experts=None if args.reference else experts,
        )  # fmt: skip
    write_trajectory(res.path, args.out, provenance=prov)
    out = {
        "ratio": ratio,
        "guide": ev["guide"],
        "judge": ev.get("judge"),
        "judges": ev.get("judges", {}),
        "control": ev["control"],
        "lowpass_control": ev.get("lowpass"),
        "retiming_control": ev.get("control_retiming"),
        "indicators": {"before": ev["indicators"]["before"], "after": ev["indicators"]["after"]},
        "back_and_forth_own_chord": ev.get("back_and_forth_own_chord"),
        "deviation": ev["deviation"],
        "economy": ev["economy"],
        "voluntary_sparc": ev["voluntary_sparc"],
        "reversal_scales": ev["reversal_scales"],
        "arms": ev["arms"],
        "plausibility": res.plausibility,
        "steps_run": res.steps_run,
        "stop_reason": res.stop_reason,
        "steps_per_second": res.steps_per_second,
        "resampled": res.resampled,
        "seconds": seconds,
        "out": str(args.out),
        "report": str(args.report) if args.report else None,
    }
    if args.json:
        print_json(json_finite(out))
        return 0
    w = sys.stdout.write
    w(f"suggested path written to {args.out} (b/a = {ratio:g}, {res.steps_run} steps, ")
    why = "stopped early: the loss stalled" if res.stop_reason == "stalled" else "step limit"
    w(f"{why}, {seconds:.1f} s)\n")
    w(f"{'skill level':24s} {'before':>9s} {'after':>9s} {'change %':>9s}\n")
    rows = [("guide", ev["guide"])]
    for name, jv in ev.get("judges", {}).items():
        rows += [(name, jv), ("  random control", jv["control"])]
        if "lowpass" in jv:
            rows.append(("  low-pass control", jv["lowpass"]))
    for who, sc in rows:
        w(f"{who:24s} {sc['before']:9.3f} {sc['after']:9.3f} {sc['improvement_pct']:9.1f}\n")
    arms = ev.get("arms") or []
    head = f"indicator ({' + '.join(arms)})" if arms else "indicator"
    w(f"{head:24s} {'before':>9s} {'after':>9s}\n")
    if arms:
        w("  (each arm alone, then joined: travel, counts and speed energy summed, tremor "
          "power pooled, the rest averaged)\n")  # fmt: skip
    for k, b in ev["indicators"]["before"].items():
        label = "back_and_forth *" if k == "back_and_forth" else k
        w(f"{label:24s} {b:9.4g} {ev['indicators']['after'][k]:9.4g}\n")
    own = ev.get("back_and_forth_own_chord")
    if own and "back_and_forth" in ev["indicators"]["before"]:
        w(f"{'back_and_forth, own chord':24s} {own['before']:9.4g} {own['after']:9.4g}\n")
    e = ev["economy"]
    w(f"{'voluntary path length':24s} {e['before']:9.4g} {e['after']:9.4g}\n")
    vs = ev["voluntary_sparc"]
    w(f"{'sparc, voluntary speed':24s} {vs['before']:9.4g} {vs['after']:9.4g}\n")
    sc = ev["reversal_scales"]
    for m, b, a in zip(sc["multiples"], sc["before"], sc["after"], strict=True):
        if m != 1:
            w(f"{f'back_and_forth {m:g}x chord':24s} {b:9.4g} {a:9.4g}\n")
    if "back_and_forth" in ev["indicators"]["before"]:
        w(f"{BACK_AND_FORTH_FOOTNOTE}\n")
    d = ev["deviation"]
    w(
        f"deviation: mean {d['mean_mm']:.3f} {d['units']}, max {d['max_mm']:.3f} {d['units']}, "
        f"{100 * d['mean_pupil_fraction']:.2f} % of the {d['scale_kind'].replace('_', ' ')}, "
        f"DTW {d['dtw']:.3f}; off the novice's route: mean "
        f"{100 * d['route_mean_fraction']:.2f} %\n"
    )
    if d.get("arms"):  # the figures above join the arms' channels in one distance
        w(
            "  each arm: "
            + "; ".join(
                f"{a} mean {v['mean_mm']:.3f} {d['units']}, max {v['max_mm']:.3f}"
                for a, v in d["arms"].items()
            )
            + " (above: the distance over all the arms' channels together)\n"
        )
    w(f"plausibility, share of samples: {plausibility_summary(res.plausibility)}\n")
    if res.skill_reduction < DEAD_ZONE_REDUCTION:
        advice = "" if ratio == 0 else "; try a larger --ratio"
        w(f"{weak_pull_note(res.skill_reduction, ratio)}{advice}\n")
    if args.report:
        w(f"report: {args.report}\n")
    return 0


def run_evaluate(args: argparse.Namespace) -> int:
    """Load the models and data, run the experiments, write tables, figures and a report.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``model`` (the guide), ``data``, ``--judge`` (repeatable;
        the first is the primary), ``--format``, ``--task``, ``--ratios`` (comma-separated
        b/a values), ``--steps``, ``--seed``, ``--seed-repeats``, ``--workers``, ``--out``
        (the report folder) and ``--json``.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    SurgpathInputError
        When ``--out`` may not be written, ``--steps`` is below 1, ``--seed`` is negative,
        ``--ratios`` are not non-negative finite numbers (or one is empty),
        ``--seed-repeats`` is negative, or no trial of the data has the guide's channels.
    """
    _threads()
    from surgpath.data import load_dataset
    from surgpath.io_utils import check_output_path, library_versions
    from surgpath.report.reports import build_evaluate_report
    from surgpath.skill.store import load_model
    from surgpath.transfer.construct import ConstructionConfig
    from surgpath.transfer.experiments import check_evaluate_folder, run_experiments

    check_output_path(args.out, folder=True)
    check_evaluate_folder(args.out)  # before any work: never over a folder of other contents
    _check_steps(args.steps)
    _check_seed(args.seed)
    ratios = _parse_ratios(args.ratios)
    if args.seed_repeats < 0:
        raise SurgpathInputError(f"--seed-repeats must be >= 0, got {args.seed_repeats}")
    from surgpath.workers import check_workers, default_workers

    workers = default_workers() if args.workers is None else check_workers(args.workers)
    guide = load_model(args.model)
    judge = _load_judges(args.judge)
    # the workers load the models themselves, from the folders, under the same names
    folders = dict(zip(judge, args.judge, strict=True))
    opts: dict[str, Any] = {}
    if args.task:
        opts["tasks"] = [args.task]
    opts.update(gap_load_options(args))
    trajs = fill_loaded_gaps(load_dataset(args.data, format=args.format, **opts), args)
    trajs = [t for t in trajs if all(c in t.channels for c in guide.channels)]
    if not trajs:
        raise SurgpathInputError(
            f"no trial in DATA has the model's channels {list(guide.channels)}", path=args.data
        )
    from surgpath.transfer.rates import at_rate, same_rate

    other = sorted({t.rate for t in trajs if guide.rate and not same_rate(t.rate, guide.rate)})
    if other:
        trajs = [at_rate(t, guide.rate, "trial") for t in trajs]
        sys.stderr.write(
            f"note: trials at {', '.join(f'{r:g}' for r in other)} Hz are resampled to the "
            f"guide's {guide.rate:g} Hz; the experiments' paths are at {guide.rate:g} Hz\n"
        )
    from surgpath.data.gaps import gap_samples_filled

    t0 = time.perf_counter()
    record = {
        "command": command_line(args),
        "guide": str(args.model),
        "judges": [str(j) for j in args.judge or []],
        "data": str(args.data),
        "format": args.format,
        "task": args.task,
        "ratios": list(ratios),
        "steps": args.steps,
        "workers": workers,
        "seed": args.seed,
        "resampled_from_hz": other,
        "fill_gaps_s": args.fill_gaps_s,
        "gap_samples_filled": gap_samples_filled(trajs),
        "versions": library_versions(),
    }

    def finish(staged: Any) -> None:
        # into the new folder before it replaces the old one: a report that fails leaves
        # the earlier evaluation as it was
        build_evaluate_report(
            Path(staged.out_dir) / "report.html", staged, trajs, source=str(args.data),
            record=record,
        )  # fmt: skip

    with progress_bar("experiments") as bar:
        res = run_experiments(
            args.model if workers > 1 else guide,
            folders if workers > 1 else judge,
            trajs,
            args.out,
            ratios=ratios,
            progress=bar,
            config=ConstructionConfig(steps=args.steps, seed=args.seed),
            name=Path(args.data).name,
            seed_repeats=args.seed_repeats,
            workers=workers,
            finish=finish,
        )
    report = Path(res.out_dir) / "report.html"
    out = {
        "out": str(res.out_dir),
        "report": str(report),
        "tables": {k: str(v) for k, v in res.tables.items()},
        "figures": {k: str(v) for k, v in res.figures.items()},
        "summary": res.summary,
        "rows": res.rows,
        "seconds": time.perf_counter() - t0,
    }
    out["trial_choice"] = res.choice
    if args.json:
        print_json(json_finite(out))
    else:
        for role in ("novice", "expert"):
            if role in res.choice:
                sys.stdout.write(f"{role}: {res.choice[role]}\n")
        sys.stdout.write(
            "  (control = same-size random change, low-pass = the novice filtered to the same "
            "tremor; reductions are negative)\n"
        )
        from surgpath.transfer.constraints import length_scale

        kind = length_scale(trajs[0], guide.channels)[1].replace("_", " ")
        for line in experiment_lines(res.summary, scale=f"the {kind}"):
            sys.stdout.write(line + "\n")
        sys.stdout.write(f"  (back-and-forth: {BACK_AND_FORTH_FOOTNOTE.removeprefix('* ')})\n")
        sys.stdout.write(
            f"every column: {res.tables['md']}\nwritten to {res.out_dir} (report: {report})\n"
        )
    return 0


def _subject_names(values: list[str]) -> set[str]:
    """The ``--exclude-subject`` names (repeated or comma-separated); each value names one."""
    for arg in values:
        if not any(v.strip() for v in arg.split(",")):
            raise SurgpathInputError(
                f"--exclude-subject must name a subject (or several, comma-separated), got {arg!r}"
            )
    return {v.strip() for arg in values for v in arg.split(",") if v.strip()}


def _subjects_to_exclude(values: list[str], trajs: list, data: str) -> set[str]:
    """The ``--exclude-subject`` names (repeated or comma-separated), each one in the data."""
    names = _subject_names(values)
    present = {t.subject for t in trajs}
    unknown = sorted(names - present)
    if unknown:
        raise SurgpathInputError(
            f"--exclude-subject {', '.join(unknown)}: no such subject "
            f"(the data has {', '.join(sorted(present))})",
            path=data,
        )
    return names


def run_train_judge(args: argparse.Namespace) -> int:
    """Load the cohort, train the judge, save it with its input transform.

    The judge folder gets ``judge_training.json`` (the judge's description, the data,
    excluded subjects, epochs run, time and versions) beside the model.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``data``, ``--out`` (the judge folder), ``--input``,
        ``--format``, ``--task``, ``--exclude-subject``, ``--arch``, ``--seed``,
        ``--epochs``, ``--members`` and ``--json``.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    SurgpathInputError
        When ``--out`` holds something other than a judge model, ``--epochs`` or
        ``--members`` is below 1, ``--seed`` is negative, an ``--exclude-subject`` names no
        subject or one not in the data, or the kept trials are not both experts and novices.
    """
    _threads()
    from surgpath.data import load_dataset
    from surgpath.io_utils import atomic_write_json, check_replaceable, library_versions
    from surgpath.skill.store import CONFIG
    from surgpath.transfer.judge import save_judge, train_judge

    check_replaceable(args.out, CONFIG, "judge model")  # before the training, not after it
    if args.epochs < 1:
        raise SurgpathInputError(f"--epochs must be at least 1, got {args.epochs}")
    if args.members < 1:
        raise SurgpathInputError(f"--members must be at least 1, got {args.members}")
    _check_seed(args.seed)
    _subject_names(args.exclude_subject)  # before the data is read
    opts: dict[str, Any] = {"tasks": [args.task]} if args.task else {}
    opts.update(gap_load_options(args))
    trajs = fill_loaded_gaps(load_dataset(args.data, format=args.format, **opts), args)
    excluded = _subjects_to_exclude(args.exclude_subject, trajs, args.data)
    kept = [t for t in trajs if t.label in ("expert", "novice") and t.subject not in excluded]
    if len({t.label for t in kept}) < 2:
        raise SurgpathInputError(
            f"{len(kept)} expert/novice trials: a judge needs both", path=args.data
        )
    t0 = time.perf_counter()
    with progress_bar(f"judge ({args.input}, {args.arch})") as bar:
        judge = train_judge(
            kept, kind=args.input, seed=args.seed, epochs=args.epochs, arch=args.arch,
            progress=bar, members=args.members,
        )  # fmt: skip
    judge.model.meta["data_source"] = str(args.data)
    save_judge(judge, args.out)
    info = {
        **judge.describe(),
        "out": str(args.out),
        "data": str(args.data),
        "excluded_subjects": sorted(excluded),
        "epochs_run": judge.meta["training"]["epochs_run"],
        "seconds": time.perf_counter() - t0,
        "versions": library_versions(),
    }
    atomic_write_json(Path(args.out) / "judge_training.json", json_finite(info))
    if args.json:
        print_json(json_finite(info))
    else:
        sys.stdout.write(
            f"{args.input} judge ({args.arch} x {args.members}, seed {args.seed}) trained on "
            f"{len(kept)} trials "
            f"of {len(info['subjects'] or [])} subjects in {info['seconds']:.1f} s: {args.out}\n"
        )
    return 0
