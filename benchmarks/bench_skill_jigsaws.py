"""Skill model quality on the real JIGSAWS release (knot tying here; any task present).

For each task found under the JIGSAWS root and each architecture (``fftcnn``, ``fcn``):
letter labels under LOSO, letter labels under LOUO, GRS labels (top vs bottom third) under
LOUO; trial-level accuracy and macro-F1. Named baselines: the indicators-only logistic
regression on the same splits, and the published anchors (Ismail Fawaz et al. 2018 FCN LOSO
92.1 % knot tying; Zia & Essa 2018 LOSO 99.9 %). Targets: letter LOSO trial accuracy >= 0.99;
GRS LOUO trial macro-F1 >= 0.85 (knot tying, suturing), >= 0.70 (needle passing).

Skips (exit 0, with a message) when the data is absent. Data: ``--root`` or
``$SURGPATH_JIGSAWS`` or ``../shared/data/jigsaws`` beside the repository.

Run: ``python benchmarks/bench_skill_jigsaws.py [--arch fftcnn fcn] [--epochs 30]``
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from surgpath.data.jigsaws import load_jigsaws
from surgpath.data.labels import binary_labels
from surgpath.skill.baseline import run_baseline_protocol
from surgpath.skill.config import TrainConfig, default_net_config
from surgpath.skill.train import run_protocol

REPO = Path(__file__).resolve().parents[1]
CASES = (("letter", "loso"), ("letter", "louo"), ("grs", "louo"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default_root = os.environ.get("SURGPATH_JIGSAWS", str(REPO.parent / "shared/data/jigsaws"))
    ap.add_argument("--root", default=default_root)
    ap.add_argument("--arch", nargs="+", default=["fftcnn", "fcn"])
    ap.add_argument("--epochs", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-baseline", action="store_true")
    args = ap.parse_args()
    root = Path(args.root)
    if not root.is_dir():
        print(f"JIGSAWS not found at {root}: skipped")
        return
    tc = TrainConfig() if args.epochs is None else TrainConfig(epochs=args.epochs)
    res = load_jigsaws(root)
    tasks = sorted({t.task for t in res.trajectories})
    print(f"{len(res.trajectories)} trials, tasks {tasks}; {len(res.problems)} problems")
    for task in tasks:
        trajs = [t for t in res.trajectories if t.task == task]
        for labels, protocol in CASES:
            kept, y = binary_labels(trajs, labels)
            head = (f"{task} {labels}/{protocol} ({len(kept)} trials, {int(y.sum())} expert, "
                    f"{len(set(t.subject for t in kept))} subjects)")  # fmt: skip
            base = None
            if not args.no_baseline:
                base = run_baseline_protocol(kept, y, protocol)["overall"]
                head += (f": baseline trial acc {base['trial_accuracy']:.3f} "
                         f"F1 {base['trial_macro_f1']:.3f}")  # fmt: skip
            print(head)
            for arch in args.arch:
                t0 = time.perf_counter()
                rep = run_protocol(
                    kept, y, protocol, config=default_net_config(arch), seed=args.seed,
                    train_config=tc,
                )  # fmt: skip
                o = rep["overall"]
                ratio = ""
                if base is not None:
                    r = o["trial_macro_f1"] / max(base["trial_macro_f1"], 1e-9)
                    ratio = f"; F1 vs baseline {r:.2f}x"
                auc = "n/a" if o["roc_auc"] is None else f"{o['roc_auc']:.3f}"
                print(f"  {arch:7s} trial acc {o['trial_accuracy']:.3f} "
                      f"F1 {o['trial_macro_f1']:.3f} "
                      f"AUC {auc} window acc {o['window_accuracy']:.3f}{ratio}; "
                      f"{time.perf_counter() - t0:.0f} s")  # fmt: skip


if __name__ == "__main__":
    main()
