"""Quality of path construction, judged honestly (issue 4 targets), synthetic and JIGSAWS.

Synthetic: a 40-trial dataset (seed 0); the guide (three FFT-CNNs as the demo's, seed 0,
noise- and smoothing-augmented training) is trained on every trial; three judges (FCN, seed 1, 60
epochs, three members each as the demo's; inputs position, velocity, position + velocity:
:func:`surgpath.transfer.judge.train_judge`) on an independent cohort of 16 other surgeons
(96 trials, dataset seed 101); each judge's trial-level AUC and accuracy on the 40 trials
(surgeons it never saw) are printed beside its verdicts, then the adversarial control (PGD on
the guide alone, 10 and 30 microns: the guide must be fooled, the judges not). The paper's
experiments a-c then run
(:func:`surgpath.transfer.experiments.run_experiments`), every judge side by side.
JIGSAWS knot tying (when ../shared/data/jigsaws exists): letter labels (E vs N), guide (one
FFT-CNN: see ``JIGSAWS_GUIDE_MEMBERS``) on all trials, the judges on the subjects not involved
in the transfer (their AUC on the involved subjects' trials is printed); experiment at b/a =
1.5 and 5. With ``--literal-judges`` the judges are instead trained, as issue 4 words it,
"without the expert and novice trials being transferred": every trial except those the
experiments transfer from or to (so they know the surgeons; stricter is the default).

Baselines (named), per judge: (1) the same-size random control (phase-randomised
``P - N``), printed as the ratio judge gain / control gain; (2) the filter control: the
novice low-passed to the same tremor reduction (:func:`surgpath.transfer.honesty.
matched_lowpass`). Improvements are relative (``100 (after - before) / before``, the paper's
convention); points are in the CSV tables.

With ``--oracle``, each position judge is also used as its *own* guide (a
ceiling, not a result: the judge is then no longer independent): how far the path space
and the deviation budget let that judge move at all, against a random control of the same
size, scored by the same judge, and what the other judges say of it.

Targets (issue 4): judge-measured gain >= 20 % at b/a 5 and >= 41 % at b/a 100, the random
control's gain under a quarter of it; tremor and back-and-forth -30 % at b/a 5, SPARC and
LDLJ improving; on JIGSAWS knot tying at b/a 5 a judge gain >= 13 % and tremor -18.4 %. The
judge/control ratio is printed as n/a (with the reason) when the control's gain, or both
gains, round to zero: a ratio of two zeros is no evidence.

Run: python benchmarks/bench_transfer_quality.py [--quick | --jigsaws-only [--literal-judges]]
[--oracle] [--config NAME=JSON ...] [--out DIR]: each ``--config`` is a named set of
``ConstructionConfig`` overrides (e.g. ``--config base='{"backtrack_weight": 0,
"evenness_weight": 0}'``); all run on the same guide and judges, so their figures compare
within one run (default: one, the defaults). The experiments' tables and figures go to
``--out`` (default /tmp/surgpath_bench_transfer; its ``synthetic_NAME`` and
``jigsaws_NAME`` folders are replaced).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import torch

from _machine import cpu_model
from surgpath.data.synthetic import generate_dataset
from surgpath.demo import DemoConfig, guide_recipe
from surgpath.skill.train import train_model
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.experiments import choose_trials, run_experiments
from surgpath.transfer.guide import as_guide
from surgpath.transfer.judge import adversarial_perturbation, score, train_judge

REPO = Path(__file__).resolve().parents[1]
JIGSAWS = REPO.parent / "shared" / "data" / "jigsaws"
OUT = Path("/tmp/surgpath_bench_transfer")
# a gain (percent) smaller than this in magnitude prints as 0.0: no ratio is taken of it
NEAR_ZERO_PCT = 0.05


def labels(trajs):
    keep = [t for t in trajs if t.label in ("expert", "novice")]
    return keep, np.array([1 if t.label == "expert" else 0 for t in keep])


def held_out_auc(model, trajs):
    """Trial-level ROC AUC and accuracy (threshold 0.5) of ``model`` on ``trajs``."""
    from surgpath.skill.metrics_eval import roc_auc
    from surgpath.transfer.judge import score

    trajs, y = labels(trajs)
    s = np.array([score(model, t) for t in trajs])
    return roc_auc(y, s), float(np.mean((s > 0.5) == y)), len(trajs)


KINDS = ("position", "velocity", "position+velocity")


def judge_name(kind):
    return "judge" if kind == "position" else f"judge_{kind.replace('+', '_')}"


JUDGE_MEMBERS = DemoConfig().judge_members  # as the demo's judges
GUIDE_MEMBERS = DemoConfig().guide_members  # as the demo's guide
# JIGSAWS knot tying keeps one network: with three (session 6) the suggestion removed less
# tremor (-11.9 % against -32.8 % at b/a 5) and no judge moved with either (0.0 %)
JIGSAWS_GUIDE_MEMBERS = 1


def independent_judges(cohort, epochs=60):
    """FCN judges (seed 1, the demo's members each), one per input kind, on ``cohort`` only."""
    return {
        judge_name(k): train_judge(
            cohort, kind=k, seed=1, epochs=epochs, name=judge_name(k), members=JUDGE_MEMBERS
        )
        for k in KINDS
    }


def competence(judges, trajs, who):
    for name, j in judges.items():
        auc, acc, n = held_out_auc(j, trajs)
        print(f"{name} ({j.kind}): {who}: trial AUC {auc:.3f}, accuracy {acc:.2f} (n={n})")


def train_guide(trajs, members: int = GUIDE_MEMBERS):
    """The demo's guide recipe (:func:`surgpath.demo.guide_recipe`), seed 0."""
    trajs, y = labels(trajs)
    net, train = guide_recipe(DemoConfig(), members)
    return train_model(trajs, y, net, seed=0, train_config=train)


def gain_ratio(judge_pct: float, control_pct: float, eps: float = NEAR_ZERO_PCT) -> str:
    """The judge/control gain ratio as printed, or ``n/a (reason)`` when it means nothing.

    Parameters
    ----------
    judge_pct, control_pct : float
        The judge's and the same-size random control's relative gains (percent).
    eps : float
        Gains smaller than this in magnitude count as zero (they print as 0.0).

    Returns
    -------
    str
        E.g. ``"3.3"``; ``"n/a (judge and control gains both ~0)"``; ``"n/a (control gain ~0,
        judge +13.0 %)"``.
    """
    if abs(control_pct) < eps and abs(judge_pct) < eps:
        return "n/a (judge and control gains both ~0)"
    if abs(control_pct) < eps:
        return f"n/a (control gain ~0, judge {judge_pct:+.1f} %)"
    return f"{judge_pct / control_pct:.1f}"


def show(title, res, ratios):
    print(f"\n== {title}")
    s = res.summary
    for r in ratios:
        row = s[f"a_ratio_{r:g}"]
        for name in s.get("judges", {}):
            p = "judge" if name == "judge" else name
            jg = row[f"{p}_improvement_pct"]
            cg = row[
                "control_judge_improvement_pct" if p == "judge" else f"{p}_control_improvement_pct"
            ]
            lg = row[
                "lowpass_judge_improvement_pct" if p == "judge" else f"{p}_lowpass_improvement_pct"
            ]
            pts = row["judge_improvement_points" if p == "judge" else f"{p}_improvement_points"]
            print(
                f"b/a={r:g} {name}: {jg:+.1f} % ({pts:+.1f} points), random control {cg:+.1f} %, "
                f"low-pass control ({row['lowpass_cutoff_hz']:.1f} Hz, same tremor reduction) "
                f"{lg:+.1f} %"
            )
        jg, cg = row["judge_improvement_pct"], row["control_judge_improvement_pct"]
        print(
            f"b/a={r:g}: guide {row['guide_improvement_pct']:+.1f} %, judge {jg:+.1f} % "
            f"({row['judge_improvement_points']:+.1f} points), control (same-size random) "
            f"{cg:+.1f} %, judge/control ratio {gain_ratio(jg, cg)}; "
            f"reductions (positive: less): tremor {row['tremor_reduction_pct']:+.1f} %, "
            f"back-and-forth {row['back_and_forth_reduction_pct']:+.1f} %; SPARC "
            f"{row['sparc_improvement_pct']:+.1f} % (matched low-pass "
            f"{row['lowpass_sparc_improvement_pct']:+.1f} %; of the voluntary speed "
            f"{row['sparc_voluntary_improvement_pct']:+.1f} %), "
            f"LDLJ {row['ldlj_improvement_pct']:+.1f} %, "
            f"deviation mean {100 * row['deviation_mean_fraction']:.2f} % of scale "
            f"({row['deviation_mean_mm']:.3f} mm; route "
            f"{100 * row['deviation_route_mean_fraction']:.2f} %), {row['seconds']:.1f} s"
        )
    for k in ("b_teacher", "c_same_surgeon"):
        if k in s:
            print(
                f"{k}: judge {s[k]['judge_improvement_pct']:+.1f} %, guide "
                f"{s[k]['guide_improvement_pct']:+.1f} % (n={s[k]['n']})"
            )
    print(f"table: {res.tables['md']}")


def config_item(text: str) -> tuple[str, dict]:
    """One ``--config NAME=JSON`` value: the name and its ConstructionConfig overrides."""
    name, _, js = text.partition("=")
    if not name:
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=JSON")
    try:
        kw = json.loads(js or "{}")
    except json.JSONDecodeError as e:
        raise argparse.ArgumentTypeError(f"{text!r}: the JSON does not parse ({e})") from None
    if not isinstance(kw, dict):
        raise argparse.ArgumentTypeError(f"{text!r}: the JSON must be an object")
    if "band_edges" in kw:
        kw["band_edges"] = tuple(kw["band_edges"])
    try:
        ConstructionConfig(**kw)
    except (TypeError, ValueError) as e:
        raise argparse.ArgumentTypeError(f"{text!r}: {e}") from None
    return name, kw


def named_configs(items: list[tuple[str, dict]], steps: int) -> dict[str, ConstructionConfig]:
    """``--config`` pairs as ConstructionConfigs of ``steps`` steps (default: one, the defaults)."""
    out = {name: ConstructionConfig(steps=steps, **kw) for name, kw in items}
    return out or {"default": ConstructionConfig(steps=steps)}


def adversarial_check(guide, judges, trajs, epsilons=(0.01, 0.03)) -> None:
    """The negative control of DESIGN.md §4: PGD on the guide alone, scored by every judge.

    A guide whose gains the judges confirm must still be one that 10 gradient steps of a
    few microns fool while the judges do not follow (else the judges could be fooled too).
    """
    novice = choose_trials(trajs)[0]
    for eps in epsilons:
        adv = adversarial_perturbation(as_guide(guide), novice, epsilon=eps, steps=10)
        cells = [f"guide {score(guide, novice):.3f} -> {score(guide, adv):.3f}"]
        cells += [f"{n} {score(j, novice):.3f} -> {score(j, adv):.3f}" for n, j in judges.items()]
        print(f"adversarial control (PGD on the guide, {eps} mm, 10 steps): " + ", ".join(cells))


ORACLE_RATIOS = (5.0, 10.0, 100.0)


def oracle_bound(judges, novice, expert, cfg: ConstructionConfig) -> None:
    """Each position judge as its own guide: the most the path space lets it move (a ceiling).

    Not an independent verdict (the optimiser sees the judge). Printed per ratio: that
    judge before -> after, a phase-randomised control of the same size and spectrum
    scored by the same judge, the other judges, and the mean deviation.
    """
    from dataclasses import replace

    from surgpath.transfer.construct import construct_path
    from surgpath.transfer.honesty import deviation, random_control
    from surgpath.transfer.reference import build_reference

    before = {o: score(k, novice) for o, k in judges.items()}
    for name, j in judges.items():
        if j.kind != "position":
            continue
        g = as_guide(j.model, name=f"oracle_{name}")
        ref = build_reference(g, [expert])
        for r in ORACLE_RATIOS:
            res = construct_path(g, novice, ref, replace(cfg, ratio=r))
            sug = res.path
            dev = deviation(novice, sug, j.position_channels)
            ctrl = random_control(novice, sug, j.position_channels, seed=0)
            b, a, c = before[name], score(j, sug), score(j, ctrl)
            others = ", ".join(
                f"{o} {100 * (score(k, sug) - before[o]) / before[o]:+.1f} %"
                for o, k in judges.items()
                if o != name
            )
            print(
                f"oracle ({name} as its own guide), b/a={r:g}: {b:.3f} -> {a:.3f} "
                f"({100 * (a - b) / b:+.1f} %), random control {100 * (c - b) / b:+.1f} %; "
                f"others: {others}; deviation mean {100 * dev['mean_pupil_fraction']:.2f} % "
                f"of scale ({dev['mean_mm']:.2f} mm)"
            )


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows the whole docstring)."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="120 construction steps, synthetic judges of 20 epochs, no JIGSAWS section "
        "unless --jigsaws-only (figures not comparable with a full run)",
    )
    ap.add_argument("--jigsaws-only", action="store_true", help="only the JIGSAWS section")
    ap.add_argument(
        "--literal-judges",
        action="store_true",
        help="JIGSAWS judges trained on every trial not transferred (the issue's wording)",
    )
    ap.add_argument(
        "--oracle", action="store_true", help="also each position judge as its own guide"
    )
    ap.add_argument(
        "--config",
        action="append",
        default=[],
        type=config_item,
        metavar="NAME=JSON",
        help="a named set of ConstructionConfig overrides (repeatable)",
    )
    ap.add_argument(
        "--out",
        type=Path,
        default=OUT,
        help=f"working folder of the experiments' outputs (default {OUT})",
    )
    return ap


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring)."""
    args = build_parser().parse_args(argv)
    torch.set_num_threads(1)
    print(
        f"machine: {cpu_model()}, {os.cpu_count()} cores, torch threads "
        f"{torch.get_num_threads()}; outputs in {args.out}",
        flush=True,
    )
    quick = args.quick
    t0 = time.perf_counter()
    cfgs = named_configs(args.config, 120 if quick else 300)
    if args.jigsaws_only:
        return jigsaws(cfgs, t0, args)
    trajs = generate_dataset(40, seed=0)
    guide = train_guide(trajs)
    cohort = generate_dataset(96, seed=101, n_subjects=16)
    judges = independent_judges(cohort, epochs=20 if quick else 60)
    competence(judges, trajs, "the 40 trials of surgeons it never saw")
    adversarial_check(guide, judges, trajs)
    if args.oracle:
        novice, experts = choose_trials(trajs)[:2]
        oracle_bound(judges, novice, experts[0], next(iter(cfgs.values())))
    for name, cfg in cfgs.items():
        res = run_experiments(
            guide, judges, trajs, args.out / f"synthetic_{name}", config=cfg, name="synthetic"
        )
        show(f"synthetic, config {name} (mm, scale = pupil diameter)", res, (1.5, 5, 100))
    if not quick:
        jigsaws(cfgs, t0, args)


def jigsaws(cfgs: dict[str, ConstructionConfig], t0: float, args: argparse.Namespace) -> None:
    """Experiment (d): JIGSAWS knot tying, when the data is on this machine."""
    if JIGSAWS.is_dir():
        from surgpath.data import load_dataset

        jt = load_dataset(JIGSAWS, format="jigsaws", tasks=["Knot_Tying"])
        jt, _ = labels(jt)
        n, ex, weaker, same = choose_trials(jt)
        g2 = train_guide(jt, members=JIGSAWS_GUIDE_MEMBERS)
        if args.literal_judges:
            # the wording: without the trials being transferred (surgeons known)
            used = {n.trial_id, ex[0].trial_id, weaker.trial_id, *(t.trial_id for t in same)}
            j2 = independent_judges([t for t in jt if t.trial_id not in used])
            competence(j2, [t for t in jt if t.trial_id in used], "the transferred trials")
        else:
            # few expert surgeons: the judge leaves out the novice's and the best expert's
            # subjects (the weaker teacher's trials may be seen: judge_saw_transferred_trials)
            subj = {n.subject, ex[0].subject}
            j2 = independent_judges([t for t in jt if t.subject not in subj])
            competence(j2, [t for t in jt if t.subject in subj], f"subjects {sorted(subj)}")
        if args.oracle:
            oracle_bound(j2, n, ex[0], next(iter(cfgs.values())))
        for name, cfg in cfgs.items():
            res2 = run_experiments(
                g2,
                j2,
                jt,
                args.out / f"jigsaws_{name}",
                ratios=(1.5, 5),
                config=cfg,
                name="JIGSAWS",
            )
            show(f"JIGSAWS knot tying, config {name} (scale = workspace extent)", res2, (1.5, 5))
    else:
        print(f"JIGSAWS not found at {JIGSAWS}: experiment (d) skipped")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s; outputs in {args.out}")


if __name__ == "__main__":
    main()
