"""Skill model quality on the synthetic capsulorhexis data, leave one user out.

Trial-level macro-F1 of the CNN-FFT network (and the FCN judge) under LOUO on
``generate_dataset(n, seed, n_subjects=...)`` (default 8 surgeons x 5 trials), against the
named baseline: the indicators-only logistic regression (:mod:`surgpath.skill.baseline`) on
the same splits, and the completion time alone (the same regression on the log duration);
after each network, its trial probabilities combined with the completion time's (sum of
log-odds, :func:`surgpath.skill.baseline.combine_log_odds`), and at the end of each seed the
baseline with the completion time, then with every network too (does a network add evidence
to what the indicators and the clock already give?). Also printed, two ceilings of the
data itself: an oracle that knows each trial's mean mechanism skill (1.000 means no label
noise), and the *observable* ceiling: a logistic regression on the trial's realised plan
(``meta["plan"]`` and the other draws the generator records: overshoots, hesitations,
blending, grasp pauses, duration spread, radius error and wander, segments, speed, tremor
amplitude), fitted on an independent cohort of 200 surgeons x 5 trials. The plan holds
everything the motion shows about skill and more (no tracker noise, no tremor masking, exact
counts), so no model of the motion can be expected to beat it by much. The same plan
regression is also run under the benchmark's own LOUO splits (fitted on the other 7
surgeons' plans only): what the protocol's training size allows even with exact counts.
Target (the paper's 99 % F1): trial macro-F1 >= 0.99.

Run: ``python benchmarks/bench_skill_synthetic.py [--seeds 0 1] [--arch fftcnn fcn]
[--n 100 --subjects 20]``
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch

from _machine import cpu_model
from surgpath.data.labels import binary_labels
from surgpath.data.synthetic import EXPERT_THRESHOLD, MECHANISMS, SynthParams, generate_dataset
from surgpath.skill.baseline import (
    IndicatorBaseline,
    combine_log_odds,
    duration_features,
    run_baseline_protocol,
)
from surgpath.skill.config import TrainConfig, default_net_config
from surgpath.skill.metrics_eval import binary_scores
from surgpath.skill.train import run_protocol


def oracle_accuracy(trajs) -> float:
    """Share of trials whose mean mechanism skill is on their label's side of 0.5."""
    mean = np.array([np.mean([t.meta["mechanism_skill"][m] for m in MECHANISMS]) for t in trajs])
    expert = np.array([t.label == "expert" for t in trajs])
    return float(np.mean((mean > EXPERT_THRESHOLD) == expert))


def plan_features(traj) -> dict[str, float]:
    """What the generator drew for one trial (its realised plan), as classifier features."""
    m = traj.meta
    plan = m["plan"]
    moves = max(m["n_tear_submovements"], 1)
    return {
        "overshoots_per_move": plan["n_overshoots"] / moves,
        "hesitations_per_move": plan["n_hesitations"] / moves,
        "hesitation_s": plan["hesitation_s"],
        "mean_overlap": plan["mean_overlap"],
        "mean_grasp_s": plan["mean_grasp_s"],
        "duration_log_sd": plan["duration_log_sd"],
        "radius_wander_mm": plan["radius_wander_mm"],
        "flap_moves": plan["n_flap_moves"],
        "radius_error_mm": abs(m["rhexis_radius_mm"] - SynthParams().rhexis_radius_mm),
        "centre_error_mm": float(np.hypot(*m["rhexis_centre_mm"])),
        "segments": m["n_segments"],
        "moves_per_segment": moves / m["n_segments"],
        "log_speed": float(np.log(m["mean_speed_mm_s"])),
        "log_tremor": float(np.log(m["tremor_rms_mm"])),
    }


def observable_ceiling(test, seed: int, n_surgeons: int = 200, per: int = 5) -> tuple[float, float]:
    """Accuracy of a plan-feature logistic regression fitted on an independent cohort.

    Returns the accuracy on ``test`` (the benchmark's trials) and on a second independent
    cohort of ``n_surgeons // 2`` surgeons (a precise figure: 500 trials by default).
    """
    cohort = generate_dataset(n_surgeons * per, seed=10_000 + seed, n_subjects=n_surgeons)
    held = generate_dataset(n_surgeons * per // 2, seed=20_000 + seed, n_subjects=n_surgeons // 2)
    train, y_train = binary_labels(cohort, "letter")
    model = IndicatorBaseline(features=plan_features).fit(train, y_train)
    out = []
    for trajs in (test, held):
        kept, y = binary_labels(trajs, "letter")
        out.append(float(np.mean((model.predict_proba(kept) > 0.5) == (y == 1))))
    return out[0], out[1]


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring)."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument(
        "--arch",
        nargs="*",
        default=["fftcnn", "fcn"],
        help="networks (none: data ceilings and baseline only)",
    )
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--subjects", type=int, default=None, help="surgeons (default min(8, n))")
    ap.add_argument("--epochs", type=int, default=None)
    ap.add_argument(
        "--objective",
        choices=("window", "trial"),
        default="window",
        help="training objective of the networks (TrainConfig.objective)",
    )
    args = ap.parse_args(argv)
    print(
        f"machine: {cpu_model()}, {os.cpu_count()} cores, torch threads {torch.get_num_threads()}",
        flush=True,
    )
    epochs = {} if args.epochs is None else {"epochs": args.epochs}
    tc = TrainConfig(objective=args.objective, **epochs)
    print(f"networks' training objective: {tc.objective}")
    names = ["baseline", "completion time", "plan LR (LOUO)", *args.arch]
    names += [f"{a} x time" for a in args.arch]
    names += ["baseline x time", "baseline x time x networks"] if args.arch else []
    f1s: dict[str, list[float]] = {a: [] for a in names}
    for seed in args.seeds:
        data = generate_dataset(args.n, seed=seed, n_subjects=args.subjects)
        trajs, y = binary_labels(data, "letter")
        base_rep = run_baseline_protocol(trajs, y, "louo")
        base, base_pred = base_rep["overall"], base_rep["predictions"]
        f1s["baseline"].append(base["trial_macro_f1"])
        p_dur = np.array([q["expert_probability"] for q in run_baseline_protocol(
            trajs, y, "louo", features=duration_features)["predictions"]])  # fmt: skip
        dur = binary_scores(y, p_dur)
        f1s["completion time"].append(dur["macro_f1"])
        plan = binary_scores(y, np.array([q["expert_probability"] for q in run_baseline_protocol(
            trajs, y, "louo", features=plan_features)["predictions"]]))  # fmt: skip
        f1s["plan LR (LOUO)"].append(plan["macro_f1"])
        oracle = oracle_accuracy(data)
        ceiling, ceiling_held = observable_ceiling(data, seed)
        print(f"data seed {seed}: {len(trajs)} trials, {len(set(t.subject for t in trajs))} "
              f"surgeons; oracle (trial-mean mechanism skill) accuracy {oracle:.3f}; "
              f"observable ceiling (plan LR, 1000 trials of 200 other surgeons) accuracy "
              f"{ceiling:.3f} here, {ceiling_held:.3f} on 500 trials of 100 more; "
              f"the plan LR under these LOUO splits F1 {plan['macro_f1']:.3f} "
              f"(AUC {plan['roc_auc']:.3f}); "
              f"indicator baseline LOUO trial F1 {base['trial_macro_f1']:.3f} "
              f"(accuracy {base['trial_accuracy']:.3f}, AUC {base['roc_auc']:.3f}); "
              f"completion time alone F1 {dur['macro_f1']:.3f} (AUC {dur['roc_auc']:.3f})",
              flush=True)  # fmt: skip
        p_nets = []
        for arch in args.arch:
            t0 = time.perf_counter()
            rep = run_protocol(trajs, y, "louo", config=default_net_config(arch), train_config=tc)
            o = rep["overall"]
            f1s[arch].append(o["trial_macro_f1"])
            ratio = o["trial_macro_f1"] / max(base["trial_macro_f1"], 1e-9)
            print(f"  {arch:7s} LOUO trial F1 {o['trial_macro_f1']:.3f} accuracy "
                  f"{o['trial_accuracy']:.3f} AUC {o['roc_auc']:.3f} window F1 "
                  f"{o['window_macro_f1']:.3f}; vs baseline {ratio:.2f}x; target 0.99; "
                  f"{time.perf_counter() - t0:.0f} s", flush=True)  # fmt: skip
            p_net = np.array([q["expert_probability"] for q in rep["predictions"]])
            p_nets.append(p_net)
            both = binary_scores(y, combine_log_odds(p_net, p_dur))
            f1s[f"{arch} x time"].append(both["macro_f1"])
            print(f"  {arch:7s} x completion time (sum of log-odds): trial F1 "
                  f"{both['macro_f1']:.3f} AUC {both['roc_auc']:.3f}", flush=True)  # fmt: skip
        if args.arch:  # every source of evidence at once: does a network add to the rest?
            p_base = np.array([q["expert_probability"] for q in base_pred])
            for name, parts in (
                ("baseline x time", [p_base, p_dur]),
                ("baseline x time x networks", [p_base, p_dur, *p_nets]),
            ):
                sc = binary_scores(y, combine_log_odds(*parts))
                f1s[name].append(sc["macro_f1"])
                print(f"  {name} (sum of log-odds): trial F1 {sc['macro_f1']:.3f} "
                      f"AUC {sc['roc_auc']:.3f}", flush=True)  # fmt: skip
    means = ", ".join(f"{k} {np.mean(v):.3f}" for k, v in f1s.items())
    print(f"mean trial F1 over seeds {args.seeds}: {means} (target 0.99)")


if __name__ == "__main__":
    main()
