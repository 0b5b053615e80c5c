"""Skill model quality on the real JIGSAWS release (knot tying here; any task present).

For each task found under the JIGSAWS root and each architecture (``fftcnn``, ``fcn``):
letter labels under LOSO, letter labels under LOUO, GRS labels (top vs bottom third) under
LOUO; trial-level accuracy, macro-F1 and ROC AUC, for every seed asked (and their mean).
Named baselines: the indicators-only logistic regression on the same splits, the
completion time alone (the same regression on the log duration), and the
published anchors (Ismail Fawaz et al. 2018 FCN LOSO 92.1 % knot tying; Zia & Essa 2018
LOSO 99.9 %). Targets: letter LOSO trial accuracy >= 0.99; GRS LOUO trial macro-F1 >= 0.85
(knot tying, suturing), >= 0.70 (needle passing). Each network's figure is followed by
its trial probabilities combined with the completion time's (sum of their log-odds,
:func:`surgpath.skill.baseline.combine_log_odds`; nothing fitted on the test trials).

Options select the input (``--fields``: kinematic fields of both slave arms, see
``surgpath.data.jigsaws.FIELD_OFFSETS``), its normalisation (``--input-scale``: ``trial``,
each trial divided by its own spread; ``global``, a training-set scale per channel) and the
training schedule (``--epochs``, ``--val-fraction`` 0 for a fixed number of epochs,
``--time-stretch``, ``--scale-jitter``); ``--velocity`` feeds the FCN first differences too.
Several ``--seeds`` also print the seed ensemble (each trial's mean expert probability).
``--nested`` runs GRS LOUO with each outer fold's setting chosen among :data:`CANDIDATES`
by an inner LOUO on that fold's training subjects only (an honest figure for a setting
that was picked by looking). Nothing is task-specific.

Skips (exit 0, with a message) when the data is absent. Data: ``--root`` or
``$SURGPATH_JIGSAWS`` or ``../shared/data/jigsaws`` beside the repository.

Run: ``python benchmarks/bench_skill_jigsaws.py [--arch fftcnn fcn] [--cases grs/louo]
[--input-scale global] [--epochs 20 --val-fraction 0] [--seeds 0 1 2] [--nested]``
The GRS recipe: ``--cases grs/louo --arch fcn --input-scale global --epochs 20
--val-fraction 0 --time-stretch 0 --scale-jitter 0 --seeds 0 1 2 3 4``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch

from _machine import cpu_model
from surgpath.data.jigsaws import FIELD_OFFSETS, load_jigsaws
from surgpath.data.labels import binary_labels
from surgpath.skill.baseline import combine_log_odds, duration_features, run_baseline_protocol
from surgpath.skill.config import INPUT_SCALES, TrainConfig, default_net_config
from surgpath.skill.metrics_eval import binary_scores
from surgpath.skill.train import run_protocol, train_model

REPO = Path(__file__).resolve().parents[1]
CASES = ("letter/loso", "letter/louo", "grs/louo")
NO_SPEED_AUG = {"time_stretch": 0.0, "scale_jitter": 0.0}
# --nested: the settings an inner LOUO on the training subjects chooses among (FCN, 20
# epochs, no early stopping): (network config overrides, training config overrides)
CANDIDATES = {
    "trial-scale, no speed aug": ({"input_scale": "trial"}, NO_SPEED_AUG),
    "global, default aug": ({"input_scale": "global"}, {}),
    "global, no speed aug": ({"input_scale": "global"}, NO_SPEED_AUG),
    "global, no speed aug, velocity": ({"input_scale": "global", "velocity": True}, NO_SPEED_AUG),
}


def _train_config(args: argparse.Namespace) -> TrainConfig:
    kw = {}
    for name in (
        "epochs", "val_fraction", "time_stretch", "scale_jitter", "objective", "members_training"
    ):  # fmt: skip
        v = getattr(args, name)
        if v is not None:
            kw[name] = v
    return TrainConfig(**kw)


def _nested_fold(job: tuple) -> dict:
    """One outer LOUO fold: inner LOUO on its training subjects picks a candidate."""
    trajs, y, tr, te, seed, members, objective, members_training = job
    inner_t, inner_y = [trajs[i] for i in tr], y[tr]
    scores = {}
    for name, (net_kw, tc_kw) in CANDIDATES.items():
        tc = TrainConfig(
            epochs=20,
            val_fraction=0.0,
            objective=objective,
            members_training=members_training,
            **tc_kw,
        )
        net = default_net_config("fcn", members=members, **net_kw)
        o = run_protocol(inner_t, inner_y, "louo", config=net, seed=seed, train_config=tc,
                         channels=trajs[0].channels)["overall"]  # fmt: skip
        scores[name] = (o["trial_macro_f1"], o["roc_auc"] or 0.0)
    best = max(CANDIDATES, key=lambda n: scores[n])  # F1, then AUC, then listed order
    net_kw, tc_kw = CANDIDATES[best]
    model = train_model(
        inner_t, inner_y, config=default_net_config("fcn", members=members, **net_kw), seed=seed,
        train_config=TrainConfig(
            epochs=20, val_fraction=0.0, objective=objective, members_training=members_training,
            **tc_kw,
        ),
        channels=trajs[0].channels,
    )  # fmt: skip
    probs = [model.predict_trial(trajs[i]) for i in te]
    return {"test": list(te), "probs": probs, "chosen": best, "inner": scores}


def run_nested(
    trajs: list,
    y: np.ndarray,
    seed: int,
    workers: int = 2,
    members: int = 1,
    objective: str = "window",
    members_training: str = "joint",
) -> None:
    """Nested LOUO: every outer fold's setting is chosen by an inner LOUO (no test data)."""
    from concurrent.futures import ProcessPoolExecutor

    from surgpath.skill.train import protocol_splits

    jobs = [
        (
            trajs,
            y,
            np.asarray(sp.train, dtype=int),
            np.asarray(sp.test, dtype=int),
            seed,
            members,
            objective,
            members_training,
        )
        for sp in protocol_splits(trajs, "louo")
    ]
    prob = np.full(len(trajs), np.nan)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for out in pool.map(_nested_fold, jobs):
            prob[out["test"]] = out["probs"]
            subj = sorted({trajs[i].subject for i in out["test"]})
            inner = "; ".join(f"{n} {f:.3f}/{a:.3f}" for n, (f, a) in out["inner"].items())
            print(f"  outer {subj}: chose {out['chosen']!r} (inner F1/AUC: {inner})", flush=True)
    done = np.isfinite(prob)
    s = binary_scores(y[done], prob[done])
    auc = "n/a" if s["roc_auc"] is None else f"{s['roc_auc']:.3f}"
    print(f"  nested LOUO, seed {seed}, {members} member(s) ({members_training}), "
          f"objective {objective}: "
          f"trial acc {s['accuracy']:.3f} "
          f"F1 {s['macro_f1']:.3f} AUC {auc} ({int(done.sum())} trials)", flush=True)  # fmt: skip
    _print_with_duration("nested", trajs, y, "louo", prob)


def completion_time_probabilities(trajs: list, y: np.ndarray, protocol: str) -> np.ndarray:
    """Out-of-fold expert probabilities of the completion-time baseline (same splits)."""
    rep = run_baseline_protocol(trajs, y, protocol, features=duration_features)
    return np.array([np.nan if q["expert_probability"] is None else q["expert_probability"]
                     for q in rep["predictions"]], dtype=float)  # fmt: skip


def _print_with_duration(
    name: str, trajs: list, y: np.ndarray, protocol: str, prob: np.ndarray
) -> None:
    """The network's trial probabilities combined with the completion time's (log-odds sum)."""
    dur = completion_time_probabilities(trajs, y, protocol)
    done = np.isfinite(prob) & np.isfinite(dur)
    s = binary_scores(y[done], combine_log_odds(prob[done], dur[done]))
    auc = "n/a" if s["roc_auc"] is None else f"{s['roc_auc']:.3f}"
    print(f"  {name:7s} x completion time (sum of log-odds): trial acc {s['accuracy']:.3f} "
          f"F1 {s['macro_f1']:.3f} AUC {auc}", flush=True)  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring)."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    default_root = os.environ.get("SURGPATH_JIGSAWS", str(REPO.parent / "shared/data/jigsaws"))
    ap.add_argument("--root", default=default_root)
    ap.add_argument("--arch", nargs="+", default=["fftcnn", "fcn"])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--fields", nargs="+", default=["xyz"], choices=sorted(FIELD_OFFSETS))
    ap.add_argument("--input-scale", default="trial", choices=INPUT_SCALES)
    ap.add_argument("--window", type=int, default=None)
    ap.add_argument(
        "--velocity", action="store_true", help="fcn: also feed first differences (velocity)"
    )
    ap.add_argument("--epochs", type=int, default=None)
    ap.add_argument("--val-fraction", type=float, default=None)
    ap.add_argument("--time-stretch", type=float, default=None)
    ap.add_argument("--scale-jitter", type=float, default=None)
    ap.add_argument("--objective", choices=("window", "trial"), default=None)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument(
        "--nested",
        action="store_true",
        help="GRS LOUO with the setting of each fold chosen by an inner LOUO (CANDIDATES)",
    )
    ap.add_argument(
        "--members", type=int, default=1, help="networks per model (an ensemble; default 1)"
    )
    ap.add_argument(
        "--members-training",
        choices=("joint", "separate"),
        default=None,
        help="an ensemble's networks side by side (joint, the default) or each on its own",
    )
    args = ap.parse_args(argv)
    print(
        f"machine: {cpu_model()}, {os.cpu_count()} cores, torch threads {torch.get_num_threads()}",
        flush=True,
    )
    root = Path(args.root)
    if not root.is_dir():
        print(f"JIGSAWS not found at {root}: skipped")
        return
    tc = _train_config(args)
    net_kw = {"input_scale": args.input_scale, "members": args.members}
    if args.window is not None:
        net_kw["window"] = args.window
    if args.velocity:
        net_kw["velocity"] = True
    res = load_jigsaws(root, fields=tuple(args.fields))
    tasks = sorted({t.task for t in res.trajectories})
    print(f"{len(res.trajectories)} trials, tasks {tasks}; {len(res.problems)} problems")
    if args.nested:
        for task in tasks:
            kept, y = binary_labels([t for t in res.trajectories if t.task == task], "grs")
            print(f"{task} grs/louo nested ({len(kept)} trials), candidates {list(CANDIDATES)}")
            for seed in args.seeds:
                run_nested(
                    kept, y, seed, members=args.members, objective=tc.objective,
                    members_training=tc.members_training,
                )  # fmt: skip
        return
    print(f"input: fields {args.fields} of both slave arms, input scale {args.input_scale}; "
          f"training: {tc.to_dict()}")  # fmt: skip
    for task in tasks:
        trajs = [t for t in res.trajectories if t.task == task]
        channels = trajs[0].channels
        for case in args.cases:
            labels, protocol = case.split("/")
            kept, y = binary_labels(trajs, labels)
            head = (f"{task} {labels}/{protocol} ({len(kept)} trials, {int(y.sum())} expert, "
                    f"{len(set(t.subject for t in kept))} subjects)")  # fmt: skip
            base = None
            if not args.no_baseline:
                base = run_baseline_protocol(kept, y, protocol)["overall"]
                dur = binary_scores(y, completion_time_probabilities(kept, y, protocol))
                head += (f": baseline trial acc {base['trial_accuracy']:.3f} "
                         f"F1 {base['trial_macro_f1']:.3f} AUC {base['roc_auc']:.3f}; "
                         f"completion time alone acc {dur['accuracy']:.3f} "
                         f"F1 {dur['macro_f1']:.3f} AUC {dur['roc_auc']:.3f}")  # fmt: skip
            print(head, flush=True)
            for arch in args.arch:
                f1s, probs = [], []
                for seed in args.seeds:
                    t0 = time.perf_counter()
                    rep = run_protocol(
                        kept, y, protocol, config=default_net_config(arch, **net_kw), seed=seed,
                        train_config=tc, channels=channels,
                    )  # fmt: skip
                    o = rep["overall"]
                    f1s.append(o["trial_macro_f1"])
                    probs.append([q["expert_probability"] for q in rep["predictions"]])
                    ratio = ""
                    if base is not None:
                        r = o["trial_macro_f1"] / max(base["trial_macro_f1"], 1e-9)
                        ratio = f"; F1 vs baseline {r:.2f}x"
                    auc = "n/a" if o["roc_auc"] is None else f"{o['roc_auc']:.3f}"
                    print(f"  {arch:7s} seed {seed} trial acc {o['trial_accuracy']:.3f} "
                          f"F1 {o['trial_macro_f1']:.3f} AUC {auc} "
                          f"window acc {o['window_accuracy']:.3f}{ratio}; "
                          f"{time.perf_counter() - t0:.0f} s", flush=True)  # fmt: skip
                    if not args.no_baseline:
                        p_net = np.array([np.nan if v is None else v for v in probs[-1]])
                        _print_with_duration(arch, kept, y, protocol, p_net)
                if len(f1s) > 1:
                    print(f"  {arch:7s} mean F1 over seeds {args.seeds}: {np.mean(f1s):.3f} "
                          f"(min {min(f1s):.3f}, max {max(f1s):.3f})", flush=True)  # fmt: skip
                    _print_ensemble(arch, y, probs)


def _print_ensemble(arch: str, y: np.ndarray, probs: list[list[float | None]]) -> None:
    """Scores of the seed ensemble: each trial's mean expert probability over the seeds."""
    p = np.array([[np.nan if v is None else v for v in row] for row in probs], dtype=float)
    done = np.isfinite(p).all(axis=0)
    s = binary_scores(y[done], p[:, done].mean(axis=0))
    auc = "n/a" if s["roc_auc"] is None else f"{s['roc_auc']:.3f}"
    print(f"  {arch:7s} seed ensemble ({len(probs)} seeds, mean probability): trial acc "
          f"{s['accuracy']:.3f} F1 {s['macro_f1']:.3f} AUC {auc}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
