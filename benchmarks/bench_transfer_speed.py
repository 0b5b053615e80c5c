"""Speed of path construction: a 60 s path at 30 Hz, 300 Adam steps, on the CPU.

Baseline (named): the naive loop that optimises each window of the path separately
(per-sample parameters, one Adam run per window), the way a window-by-window
implementation of the paper would, on the same windows as the construction (until session
13 it used a stride of a quarter window, twice as many). Its time per step is measured on
every window for a few steps and scaled to 300 steps (stated as such). The network is the
default paper
architecture (FFT-CNN, window 128), randomly initialised: speed does not depend on weights;
then the demo's guide, an ensemble of three of them.

Target (issue 4): a 60 s path with 300 Adam steps in under 10 s wall, for one network and
for the demo's guide (both printed as met / NOT met at the load of the run); the ratio
printed is the naive loop's time over the construction's. The process CPU time is printed
beside the wall time (the steadier figure on a shared machine). Takes about a minute; there
are no options.

Run: python benchmarks/bench_transfer_speed.py
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

import torch

from _machine import cpu_model
from surgpath.data.synthetic import generate_trial
from surgpath.demo import DemoConfig
from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel
from surgpath.transfer.construct import ConstructionConfig, construct_path
from surgpath.transfer.guide import as_guide, unfold_path
from surgpath.transfer.losses import gram_distance
from surgpath.transfer.reference import build_reference

STEPS = 300


def naive_seconds_per_step(
    guide, novice, reference, stride: int, steps: int = 5
) -> tuple[float, int]:
    """Per-window optimisation: each window its own per-sample Adam run.

    The windows are the construction's own (its stride), so both cover the same windows.
    """
    path = torch.as_tensor(novice.select(guide.channels).data, dtype=torch.float32)
    windows = unfold_path(path, guide.window, stride)
    name = next(k for k in reference.grams)
    t0 = time.perf_counter()
    for w in windows:
        p = w.clone().T.contiguous().requires_grad_(True)  # (L, C)
        opt = torch.optim.Adam([p], lr=1e-3)
        for _ in range(steps):
            f = guide.features(guide.windows(p, scale=1.0))
            loss = gram_distance(f[name], reference.grams[name]) + (p - w.T).square().mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    return (time.perf_counter() - t0) / steps, len(windows)


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring); it takes no options."""
    argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    ).parse_args(argv)
    torch.set_num_threads(1)
    torch.manual_seed(0)
    net = build_network(SkillNetConfig(in_channels=2, window=128)).eval()
    model = SkillModel(network=net, channels=("x", "y"), rate=30.0, stride=32)
    guide = as_guide(model)
    novice = generate_trial(0.1, seed=1)
    while novice.duration < 60:
        novice = generate_trial(0.1, seed=novice.meta["seed"] + 1)
    novice = novice.slice(0, 1800)
    expert = generate_trial(0.9, seed=2)
    reference = build_reference(guide, [expert])
    cfg = ConstructionConfig(ratio=5, steps=STEPS, patience=10**6)
    # torch's first optimiser in a process imports torch._dynamo (seconds, once): timed on
    # its own so that every construction below is measured alike
    t_imp = time.perf_counter()
    torch.optim.Adam([torch.zeros(1, requires_grad=True)])
    first_optimiser = time.perf_counter() - t_imp
    load = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    res = construct_path(guide, novice, reference, cfg)
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    sps = res.steps_run / total
    t1, c1 = time.perf_counter(), time.process_time()
    construct_path(guide, novice, reference, replace(cfg, warp=True))
    warp_total, warp_cpu = time.perf_counter() - t1, time.process_time() - c1
    t2, c2 = time.perf_counter(), time.process_time()
    construct_path(guide, novice, reference, replace(cfg, evenness_weight=1.0))
    even_total, even_cpu = time.perf_counter() - t2, time.process_time() - c2
    t3, c3 = time.perf_counter(), time.process_time()
    construct_path(guide, novice, reference, replace(cfg, reversal_weight=1.0))
    rev_total, rev_cpu = time.perf_counter() - t3, time.process_time() - c3
    # the demo's guide: three FFT-CNNs trained side by side (skill.model.Ensemble)
    members = DemoConfig().guide_members
    ens_net = build_network(SkillNetConfig(in_channels=2, window=128, members=members)).eval()
    ens = as_guide(SkillModel(network=ens_net, channels=("x", "y"), rate=30.0, stride=32))
    ens_ref = build_reference(ens, [expert])
    t4, c4 = time.perf_counter(), time.process_time()
    construct_path(ens, novice, ens_ref, cfg)
    ens_total, ens_cpu = time.perf_counter() - t4, time.process_time() - c4
    stride = cfg.stride or max(1, guide.window // 2)  # as construct_path
    naive_step, n_win = naive_seconds_per_step(guide, novice, reference, stride)
    naive_total = naive_step * STEPS
    print(
        f"machine: {cpu_model()}, {os.cpu_count()} cores, torch threads {torch.get_num_threads()}"
    )
    print(
        f"path: {novice.n_samples} samples ({novice.duration:.0f} s at 30 Hz), {n_win} windows "
        f"of {guide.window} at stride {stride} (the construction's and the naive loop's)"
    )
    print(
        f"first torch optimiser in the process (torch imports torch._dynamo, once): "
        f"{first_optimiser:.2f} s, not in the figures below"
    )
    print(f"construct_path: {res.steps_run} Adam steps in {total:.2f} s = {sps:.1f} steps/s")
    print(f"process CPU time (what an idle 2-core machine needs, 1 thread): {cpu:.2f} s")
    print(f"load average (1 min) at the start: {load:.1f} on {os.cpu_count()} cores")
    print(f"target: < 10 s wall -> {'met' if total < 10 else 'NOT met'} on this load")
    print(f"with the time warp (warp=True): {warp_total:.2f} s wall, {warp_cpu:.2f} s CPU")
    print(f"with the evenness prior (an option): {even_total:.2f} s wall, {even_cpu:.2f} s CPU")
    print(f"with the reversal prior (an option): {rev_total:.2f} s wall, {rev_cpu:.2f} s CPU")
    print(
        f"with the demo's guide ({members} FFT-CNNs): {ens_total:.2f} s wall, "
        f"{ens_cpu:.2f} s CPU -> {'met' if ens_total < 10 else 'NOT met'}"
    )
    print(
        f"baseline (naive per-window loop, {n_win} windows x {STEPS} steps, scaled from 5): "
        f"{naive_total:.1f} s; ratio naive / ours = {naive_total / total:.1f}x"
    )


if __name__ == "__main__":
    main()
