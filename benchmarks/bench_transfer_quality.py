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

Run: python benchmarks/bench_transfer_quality.py [--quick | --jigsaws-only [--literal-judges]]
[--oracle] [--config NAME=JSON ...]: each ``--config`` is a named set of
``ConstructionConfig`` overrides (e.g. ``--config base='{"backtrack_weight": 0,
"evenness_weight": 0}'``); all run on the same guide and judges, so their figures compare
within one run (default: one, the defaults).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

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
            f"{cg:+.1f} %, judge/control ratio {jg / cg if abs(cg) > 1e-9 else float('inf'):.1f}; "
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


def named_configs(argv: list[str], steps: int) -> dict[str, ConstructionConfig]:
    """``--config NAME=JSON`` pairs (ConstructionConfig overrides); default ``{"default": {}}``."""
    out = {}
    for i, a in enumerate(argv):
        if a == "--config" and i + 1 < len(argv):
            name, _, js = argv[i + 1].partition("=")
            kw = json.loads(js or "{}")
            if "band_edges" in kw:
                kw["band_edges"] = tuple(kw["band_edges"])
            out[name] = ConstructionConfig(steps=steps, **kw)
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


def main() -> None:
    torch.set_num_threads(1)
    quick = "--quick" in sys.argv
    t0 = time.perf_counter()
    cfgs = named_configs(sys.argv, 120 if quick else 300)
    if "--jigsaws-only" in sys.argv:
        return jigsaws(cfgs, t0)
    trajs = generate_dataset(40, seed=0)
    guide = train_guide(trajs)
    cohort = generate_dataset(96, seed=101, n_subjects=16)
    judges = independent_judges(cohort, epochs=20 if quick else 60)
    competence(judges, trajs, "the 40 trials of surgeons it never saw")
    adversarial_check(guide, judges, trajs)
    if "--oracle" in sys.argv:
        novice, experts = choose_trials(trajs)[:2]
        oracle_bound(judges, novice, experts[0], next(iter(cfgs.values())))
    for name, cfg in cfgs.items():
        res = run_experiments(
            guide, judges, trajs, OUT / f"synthetic_{name}", config=cfg, name="synthetic"
        )
        show(f"synthetic, config {name} (mm, scale = pupil diameter)", res, (1.5, 5, 100))
    if not quick:
        jigsaws(cfgs, t0)


def jigsaws(cfgs: dict[str, ConstructionConfig], t0: float) -> None:
    """Experiment (d): JIGSAWS knot tying, when the data is on this machine."""
    if JIGSAWS.is_dir():
        from surgpath.data import load_dataset

        jt = load_dataset(JIGSAWS, format="jigsaws", tasks=["Knot_Tying"])
        jt, _ = labels(jt)
        n, ex, weaker, same = choose_trials(jt)
        g2 = train_guide(jt, members=JIGSAWS_GUIDE_MEMBERS)
        if "--literal-judges" in sys.argv:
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
        if "--oracle" in sys.argv:
            oracle_bound(j2, n, ex[0], next(iter(cfgs.values())))
        for name, cfg in cfgs.items():
            res2 = run_experiments(
                g2, j2, jt, OUT / f"jigsaws_{name}", ratios=(1.5, 5), config=cfg, name="JIGSAWS"
            )
            show(f"JIGSAWS knot tying, config {name} (scale = workspace extent)", res2, (1.5, 5))
    else:
        print(f"JIGSAWS not found at {JIGSAWS}: experiment (d) skipped")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s; outputs in {OUT}")


if __name__ == "__main__":
    main()
