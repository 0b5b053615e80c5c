"""Quality of path construction, judged honestly (issue 4 targets), synthetic and JIGSAWS.

Synthetic: a 40-trial dataset (seed 0); the guide (FFT-CNN, seed 0, noise- and
smoothing-augmented training) is trained on every trial; the judge (FCN, seed 1) on an
independent cohort of 16 other surgeons (96 trials, dataset seed 101), and its trial-level
AUC on the 40 trials (surgeons it never saw) is printed beside its verdicts. The paper's
experiments a-c then run (:func:`surgpath.transfer.experiments.run_experiments`).
JIGSAWS knot tying (when ../shared/data/jigsaws exists): letter labels (E vs N), guide on all
trials, judge on the subjects not involved in the transfer (its AUC on the involved
subjects' trials is printed); experiment at b/a = 1.5 and 5.

Baseline (named): the same-size random control (phase-randomised ``P - N``), scored by the
same judge; printed as the ratio judge gain / control gain. Improvements are relative
(``100 (after - before) / before``, the paper's convention); points are in the CSV tables.

Run: python benchmarks/bench_transfer_quality.py [--quick | --jigsaws-only]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import torch

from surgpath.data.synthetic import generate_dataset
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.train import train_model
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.experiments import choose_trials, run_experiments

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


def independent_judge(n_trials=96, n_subjects=16, seed=101):
    """FCN judge (seed 1) trained on a synthetic cohort of *other* surgeons (dataset seed 101)."""
    cohort, y = labels(generate_dataset(n_trials, seed=seed, n_subjects=n_subjects))
    return train_model(
        cohort, y, SkillNetConfig(arch="fcn"), seed=1,
        train_config=TrainConfig(epochs=60, patience=12),
    )  # fmt: skip


def train_pair(trajs, exclude_subjects=(), exclude_trials=()):
    trajs, y = labels(trajs)
    guide = train_model(
        trajs,
        y,
        SkillNetConfig(arch="fftcnn"),
        seed=0,
        train_config=TrainConfig(noise_std=0.05, smooth_prob=0.3),
    )
    keep = [
        i
        for i, t in enumerate(trajs)
        if t.subject not in exclude_subjects and t.trial_id not in exclude_trials
    ]
    judge = train_model([trajs[i] for i in keep], y[keep], SkillNetConfig(arch="fcn"), seed=1)
    return guide, judge


def show(title, res, ratios):
    print(f"\n== {title}")
    s = res.summary
    for r in ratios:
        row = s[f"a_ratio_{r:g}"]
        jg, cg = row["judge_improvement_pct"], row["control_judge_improvement_pct"]
        print(
            f"b/a={r:g}: guide {row['guide_improvement_pct']:+.1f} %, judge {jg:+.1f} % "
            f"({row['judge_improvement_points']:+.1f} points), control (same-size random) "
            f"{cg:+.1f} %, judge/control ratio {jg / cg if abs(cg) > 1e-9 else float('inf'):.1f}; "
            f"tremor -{row['tremor_reduction_pct']:.1f} %, back-and-forth "
            f"-{row['back_and_forth_reduction_pct']:.1f} %, SPARC "
            f"{row['sparc_improvement_pct']:+.1f} %, LDLJ {row['ldlj_improvement_pct']:+.1f} %, "
            f"deviation mean {100 * row['deviation_mean_fraction']:.2f} % of scale "
            f"({row['deviation_mean_mm']:.3f} mm), {row['seconds']:.1f} s"
        )
    for k in ("b_teacher", "c_same_surgeon"):
        if k in s:
            print(
                f"{k}: judge {s[k]['judge_improvement_pct']:+.1f} %, guide "
                f"{s[k]['guide_improvement_pct']:+.1f} % (n={s[k]['n']})"
            )
    print(f"table: {res.tables['md']}")


def main() -> None:
    torch.set_num_threads(1)
    quick = "--quick" in sys.argv
    t0 = time.perf_counter()
    if "--jigsaws-only" in sys.argv:
        return jigsaws(ConstructionConfig(steps=300), t0)
    trajs = generate_dataset(40, seed=0)
    novice, experts, weaker, _same = choose_trials(trajs)
    excl = {novice.subject, experts[0].subject, weaker.subject}
    guide, _ = train_pair(trajs, exclude_subjects=excl)
    judge = independent_judge()
    auc, acc, n = held_out_auc(judge, trajs)
    print(
        f"judge (FCN, 16 other surgeons) on the 40 trials of surgeons it never saw: "
        f"trial AUC {auc:.3f}, accuracy {acc:.2f} (n={n})"
    )
    cfg = ConstructionConfig(steps=120 if quick else 300)
    res = run_experiments(guide, judge, trajs, OUT / "synthetic", config=cfg, name="synthetic")
    show("synthetic (mm, scale = pupil diameter)", res, (1.5, 5, 100))
    if not quick:
        jigsaws(cfg, t0)


def jigsaws(cfg: ConstructionConfig, t0: float) -> None:
    """Experiment (d): JIGSAWS knot tying, when the data is on this machine."""
    if JIGSAWS.is_dir():
        from surgpath.data import load_dataset

        jt = load_dataset(JIGSAWS, format="jigsaws", tasks=["Knot_Tying"])
        jt, _ = labels(jt)
        n, ex, _w, _sm = choose_trials(jt)
        # few expert surgeons: the judge leaves out the novice's and the best expert's
        # subjects (the weaker teacher's trials may be seen: judge_saw_transferred_trials)
        subj = {n.subject, ex[0].subject}
        g2, j2 = train_pair(jt, exclude_subjects=subj)
        auc, acc, k = held_out_auc(j2, [t for t in jt if t.subject in subj])
        print(
            f"JIGSAWS judge (FCN, without subjects {sorted(subj)}) on those subjects' trials: "
            f"trial AUC {auc:.3f}, accuracy {acc:.2f} (n={k})"
        )
        res2 = run_experiments(
            g2, j2, jt, OUT / "jigsaws", ratios=(1.5, 5), config=cfg, name="JIGSAWS"
        )
        show("JIGSAWS knot tying (scale = workspace extent)", res2, (1.5, 5))
    else:
        print(f"JIGSAWS not found at {JIGSAWS}: experiment (d) skipped")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s; outputs in {OUT}")


if __name__ == "__main__":
    main()
