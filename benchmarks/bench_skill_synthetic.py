"""Skill model quality on the synthetic capsulorhexis data, leave one user out.

Trial-level macro-F1 of the CNN-FFT network (and the FCN judge) under LOUO on
``generate_dataset(40, seed)`` (8 surgeons x 5 trials), against the named baseline: the
indicators-only logistic regression (:mod:`surgpath.skill.baseline`) on the same splits.
Target (the paper's 99 % F1): trial macro-F1 >= 0.99.

Run: ``python benchmarks/bench_skill_synthetic.py [--seeds 0 1] [--arch fftcnn fcn]``
"""

from __future__ import annotations

import argparse
import time

from surgpath.data.labels import binary_labels
from surgpath.data.synthetic import generate_dataset
from surgpath.skill.baseline import run_baseline_protocol
from surgpath.skill.config import TrainConfig, default_net_config
from surgpath.skill.train import run_protocol


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--arch", nargs="+", default=["fftcnn", "fcn"])
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--epochs", type=int, default=None)
    args = ap.parse_args()
    tc = TrainConfig() if args.epochs is None else TrainConfig(epochs=args.epochs)
    for seed in args.seeds:
        trajs, y = binary_labels(generate_dataset(args.n, seed=seed), "letter")
        base = run_baseline_protocol(trajs, y, "louo")["overall"]
        print(f"data seed {seed}: {len(trajs)} trials, {len(set(t.subject for t in trajs))} "
              f"surgeons; indicator baseline LOUO trial F1 {base['trial_macro_f1']:.3f} "
              f"(accuracy {base['trial_accuracy']:.3f}, AUC {base['roc_auc']:.3f})")  # fmt: skip
        for arch in args.arch:
            t0 = time.perf_counter()
            rep = run_protocol(trajs, y, "louo", config=default_net_config(arch), train_config=tc)
            o = rep["overall"]
            ratio = o["trial_macro_f1"] / max(base["trial_macro_f1"], 1e-9)
            print(f"  {arch:7s} LOUO trial F1 {o['trial_macro_f1']:.3f} accuracy "
                  f"{o['trial_accuracy']:.3f} AUC {o['roc_auc']:.3f} window F1 "
                  f"{o['window_macro_f1']:.3f}; vs baseline {ratio:.2f}x; target 0.99; "
                  f"{time.perf_counter() - t0:.0f} s")  # fmt: skip


if __name__ == "__main__":
    main()
