"""Speed of the skill model on 2 CPU cores: one LOUO fold and one assessment.

- Training: one leave-one-user-out fold on 40 JIGSAWS-sized trials (3000 samples at 30 Hz,
  both arms' tool tips, 6 channels), written in the JIGSAWS release layout by
  :func:`surgpath.data.fixtures.write_jigsaws_release` and loaded by the project's loader.
  Target: under 60 s. Baseline named: the 60 s budget (ratio = budget / measured).
- Assessment: ``SkillModel.assess`` on a 5-minute trial (9000 samples) after load. Target:
  under 50 ms (median of repeats). Baseline named: the 50 ms budget.

Run: ``python benchmarks/bench_skill_speed.py [--epochs 30] [--arch fftcnn] [--repeats 20]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from _machine import cpu_model
from surgpath.data.fixtures import write_jigsaws_release
from surgpath.data.jigsaws import load_jigsaws
from surgpath.data.windows import louo_splits
from surgpath.demo import DemoConfig
from surgpath.skill.config import SkillNetConfig, TrainConfig, default_net_config
from surgpath.skill.store import load_model, save_model
from surgpath.skill.train import train_model
from surgpath.trajectory import Trajectory


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring)."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--epochs", type=int, default=30, help="training epochs (default 30)")
    ap.add_argument("--arch", default="fftcnn", help="network architecture (default fftcnn)")
    ap.add_argument(
        "--repeats", type=int, default=20, help="assessments timed, median kept (default 20)"
    )
    args = ap.parse_args(argv)
    print(
        f"machine: {cpu_model()}, {os.cpu_count()} cores, torch threads {torch.get_num_threads()}",
        flush=True,
    )
    with tempfile.TemporaryDirectory() as tmp:
        fx = write_jigsaws_release(
            Path(tmp) / "jig", subjects="BCDEFGHI", trials=(1, 2, 3, 4, 5),
            length=(3000, 3000), seed=0, keep_values=False,
        )  # fmt: skip
        trajs = load_jigsaws(fx.root).trajectories
        y = np.array([1 if t.label == "expert" else 0 for t in trajs])
        split = louo_splits(trajs)[0]
        train = [trajs[i] for i in split.train]
        net = default_net_config(args.arch)
        tc = TrainConfig(epochs=args.epochs, val_fraction=0.0)  # all epochs: worst case
        t0, c0 = time.perf_counter(), time.process_time()
        model = train_model(train, y[split.train], net, seed=0, train_config=tc)
        t_fold, c_fold = time.perf_counter() - t0, time.process_time() - c0
        # test part of the fold too (predict every held-out trial)
        t1 = time.perf_counter()
        for i in split.test:
            model.predict_trial(trajs[i])
        t_test = time.perf_counter() - t1
        folder = save_model(model, Path(tmp) / "model")
        loaded = load_model(folder)
        t0_ = trajs[0]
        long = Trajectory(np.tile(t0_.data, (3, 1))[:9000], t0_.channels, t0_.rate, units="m")
        loaded.assess(long)  # warm-up
        times = []
        for _ in range(args.repeats):
            t2 = time.perf_counter()
            loaded.assess(long)
            times.append(time.perf_counter() - t2)
        # the demo's guide is an ensemble: one epoch is enough, speed does not depend on weights
        m = DemoConfig().guide_members
        ens_cfg = SkillNetConfig.from_dict({**net.to_dict(), "members": m})
        ens = train_model(
            train, y[split.train], ens_cfg, seed=0, train_config=replace(tc, epochs=1)
        )
        ens = load_model(save_model(ens, Path(tmp) / "ens"))
        ens.assess(long)
        ens_times = []
        for _ in range(args.repeats):
            t3 = time.perf_counter()
            ens.assess(long)
            ens_times.append(time.perf_counter() - t3)
    n_win = model.meta["training"]["n_train_windows"]
    med = statistics.median(times) * 1000
    print(f"LOUO fold ({len(train)} training trials x 3000 samples, {n_win} windows/epoch, "
          f"{args.epochs} epochs, {args.arch}): train {t_fold:.1f} s (CPU {c_fold:.1f} s) + test "
          f"{t_test:.2f} s; "
          f"budget 60 s, ratio {60.0 / (t_fold + t_test):.2f}x")  # fmt: skip
    print(
        f"assess 5-minute trial (9000 samples, {len(loaded.windows(long)[1])} windows): "
        f"median {med:.1f} ms over {args.repeats}; budget 50 ms, ratio {50.0 / med:.2f}x"
    )
    ens_med = statistics.median(ens_times) * 1000
    print(
        f"assess, the same trial, an ensemble of {m} ({args.arch}, the demo guide's size): "
        f"median {ens_med:.1f} ms; budget 50 ms, ratio {50.0 / ens_med:.2f}x"
    )


if __name__ == "__main__":
    main()
