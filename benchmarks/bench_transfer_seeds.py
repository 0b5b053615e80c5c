"""Synthetic transfer quality over demo seeds: is the headline a property of one seed?

For every seed the demo's chain without the video (``run_demo`` with
``DemoConfig(seed=s, video_seconds=0)``: data, guide, two independent judges, experiments),
then, for every ``--config NAME=JSON``, the experiments again on the same saved models with
that :class:`~surgpath.transfer.construct.ConstructionConfig` (the demo's steps and seed
plus the JSON's fields). Printed per seed and configuration: the guide's cross-validated
trial accuracy and the judges' competence on the demo trials (what the verdicts rest on),
then the issue-4 figures of experiment (a) at b/a 5 and 100 (position judge with its random
and matched low-pass controls, velocity judge, tremor and back-and-forth reduction, SPARC,
LDLJ, mean deviation) and the experiment (e) means. The named baseline is the ``default``
configuration (the library's defaults, as the demo runs them); the last lines give every
other configuration's mean gain against it, over the seeds.

``--guides M:S ...`` also re-trains the guide on each seed's data with ``M`` FFT-CNNs and
training seed ``S`` (the demo's recipe, :func:`surgpath.demo.guide_recipe`) and runs the
default construction with it, judged by the same judges: how much of a figure is the guide's
draw. Rows ``guide M:S``; the last lines add the mean over the guides of each size.

Run: ``python benchmarks/bench_transfer_seeds.py [--seeds 0 1 2]
[--config off='{"reversal_weight": 0}'] [--guides 3:1 3:7 5:0]`` (about 4 minutes per seed,
1.5 minutes per extra configuration or guide on 2 cores).

Targets (issue 4, judged by the position judge on the demo's novice): gain >= 20 % at b/a 5
and >= 41 % at b/a 100, the same-size random control's gain under a quarter of it; this
benchmark asks whether they hold over seeds, configurations and guides.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from _machine import cpu_model
from surgpath.data.labels import binary_labels
from surgpath.demo import DemoConfig, guide_recipe, run_demo
from surgpath.skill.store import load_model, load_report
from surgpath.skill.train import train_model
from surgpath.trajectory import read_dataset
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.experiments import run_experiments
from surgpath.transfer.judge import load_judge

ROW_KEYS = (
    ("judge_improvement_pct", "pos"),
    ("control_judge_improvement_pct", "random"),
    ("lowpass_judge_improvement_pct", "low-pass"),
    ("judge_velocity_improvement_pct", "vel"),
    ("tremor_reduction_pct", "tremor-"),
    ("back_and_forth_reduction_pct", "bf-"),
    ("back_and_forth_2x_reduction_pct", "bf2x-"),
    ("sparc_improvement_pct", "SPARC"),
    ("sparc_voluntary_improvement_pct", "SPARC vol"),
    ("ldlj_improvement_pct", "LDLJ"),
)


def line(summary: dict, key: str) -> str:
    """One summary row as ``name value`` pairs (deviation in percent of the pupil)."""
    row = summary.get(key)
    if not row:
        return f"{key}: -"
    parts = [f"{short} {row.get(k, float('nan')):+.1f}" for k, short in ROW_KEYS]
    parts.append(f"dev {100 * row.get('deviation_mean_fraction', float('nan')):.2f} %")
    return f"{key}: " + ", ".join(parts)


def parse_configs(items: list[str]) -> dict[str, dict]:
    """``NAME=JSON`` pairs (``default`` is always first and means no change)."""
    out: dict[str, dict] = {"default": {}}
    for item in items:
        name, _, js = item.partition("=")
        out[name] = json.loads(js) if js else {}
    return out


def config_arg(text: str) -> str:
    """Check one ``--config NAME=JSON`` value (an argparse type): a name and a JSON object."""
    name, _, js = text.partition("=")
    try:
        ok = bool(name) and isinstance(json.loads(js) if js else {}, dict)
    except json.JSONDecodeError as e:
        raise argparse.ArgumentTypeError(f"{text!r}: the JSON does not parse ({e})") from None
    if not ok:
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=JSON (a JSON object)")
    return text


def guide_arg(text: str) -> str:
    """Check one ``--guides MEMBERS:SEED`` value (an argparse type): two integers, members >= 1."""
    parts = text.split(":")
    if len(parts) != 2 or not all(p.strip().lstrip("-").isdigit() for p in parts):
        raise argparse.ArgumentTypeError(f"{text!r}: expected MEMBERS:SEED, e.g. 3:1")
    if int(parts[0]) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: MEMBERS must be at least 1")
    return text


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring)."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--seeds", type=int, nargs="+", default=[0, 1, 2], help="demo seeds (default 0 1 2)"
    )
    ap.add_argument(
        "--config",
        action="append",
        default=[],
        type=config_arg,
        metavar="NAME=JSON",
        help="a named set of ConstructionConfig overrides (repeatable)",
    )
    ap.add_argument("--out", default=None, help="keep the outputs here (default: a temp folder)")
    ap.add_argument(
        "--guides",
        nargs="*",
        default=[],
        type=guide_arg,
        metavar="MEMBERS:SEED",
        help="also re-train guides of MEMBERS FFT-CNNs with training seed SEED",
    )
    args = ap.parse_args(argv)
    print(
        f"machine: {cpu_model()}, {os.cpu_count()} cores, torch threads {torch.get_num_threads()}",
        flush=True,
    )
    configs = parse_configs(args.config)
    # row name -> (networks, training seed) of each re-trained guide
    guides = {f"guide {g}": tuple(int(v) for v in g.split(":")) for g in args.guides}
    configs.update({name: {} for name in guides})
    root = Path(args.out or tempfile.mkdtemp(prefix="surgpath_seeds_"))
    keys = ("a_ratio_5", "a_ratio_100", "e_novices_5", "e_novices_100")
    gains: dict[str, dict[str, list[float]]] = {n: {k: [] for k in keys} for n in configs}
    t0 = time.perf_counter()
    for seed in args.seeds:
        cfg = DemoConfig(seed=seed, video_seconds=0)
        res = run_demo(root / f"seed{seed}", cfg)
        record = json.loads((res.out_dir / "demo.json").read_text())
        cv = (load_report(res.out_dir / "guide") or {}).get("overall", {})
        comp = record["judge_competence_on_demo_trials"]
        print(
            f"seed {seed}: guide {cfg.protocol.upper()} trial accuracy "
            f"{cv.get('trial_accuracy', np.nan):.3f} (AUC {cv.get('roc_auc', np.nan):.3f}); "
            + "; ".join(
                f"{n} AUC {c['roc_auc']:.3f} accuracy {c['accuracy']:.3f} on the demo trials"
                for n, c in comp.items()
            ),
            flush=True,
        )
        summaries = {"default": res.summary}
        if len(configs) > 1:
            guide = load_model(res.out_dir / "guide")
            judges = {n: load_judge(res.out_dir / n, n) for n in comp}
            trajs = read_dataset(res.out_dir / "data")
        for name, over in configs.items():
            if name == "default":
                continue
            model = guide
            if name in guides:
                members, gseed = guides[name]
                net, train = guide_recipe(cfg, members)
                kept, y = binary_labels(trajs)
                model = train_model(kept, y, config=net, seed=gseed, train_config=train)
            summaries[name] = run_experiments(
                model,
                judges,
                trajs,
                root / f"seed{seed}_{name}",
                ratios=cfg.ratios,
                config=ConstructionConfig(steps=cfg.steps, seed=cfg.seed, **over),
                n_controls=cfg.n_controls,
                figures=False,
                extra_novices=cfg.extra_novices,
            ).summary
        for name, summ in summaries.items():
            for k in keys:
                print(f"  {name:10s} {line(summ, k)}", flush=True)
                gains[name][k].append(float(summ.get(k, {}).get("judge_improvement_pct", np.nan)))
    print(f"\nmean position-judge gain over seeds {args.seeds} (named baseline: default):")
    for name, per in gains.items():
        cells = []
        for k in keys:
            m = float(np.nanmean(per[k]))
            d = m - float(np.nanmean(gains["default"][k]))
            cells.append(
                f"{k} {m:+.1f} %" + ("" if name == "default" else f" ({d:+.1f} vs default)")
            )
        print(f"  {name:10s} " + ", ".join(cells))
    sizes = sorted({m for m, _ in guides.values()} | ({cfg.guide_members} if guides else set()))
    for m in sizes:
        names = [name for name, (gm, _) in guides.items() if gm == m]
        names += ["default"] if m == cfg.guide_members else []
        cells = [f"{k} {np.nanmean([v for n in names for v in gains[n][k]]):+.1f} %" for k in keys]
        print(f"  mean of {len(names)} guides of {m} network(s) (the default's included where "
              f"it has {m}): " + ", ".join(cells))  # fmt: skip
    print(f"total {time.perf_counter() - t0:.0f} s; outputs in {root}")


if __name__ == "__main__":
    main()
