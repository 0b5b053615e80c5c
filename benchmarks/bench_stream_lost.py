"""The live stream through dropouts: how far lost samples move the suggestion.

A device or tracker that loses the instrument sends samples without a position (``null``
in every channel). The stream reports each as state ``lost`` and fills it for the
optimiser on the line between the samples around it (``surgpath.feedback.stream``). This
benchmark streams one novice (``bench_stream.py``'s small guide and 60 s novice, or
``--model/--expert/--novice``) with updates inline (deterministic) twice per setting:

* **baseline**: every sample present;
* **with dropouts**: a burst of ``K`` lost samples every ``--every`` seconds (K from
  ``--bursts``, e.g. 3, 8, 15 samples: 0.1, 0.27, 0.5 s at 30 Hz).

Per setting: the share of samples lost, whether every sample got its message, the count of
updates, and the distance between the suggested positions of the two streams, over the
samples both have (mean, 95th percentile, max; in the path's units) and over the second
after each burst (where the filled line is inside the optimised span), beside the mean
distance of the suggestion from the trainee's samples in the baseline (the size of the
change the dropouts could spoil). Two controls: the same novice with the lost samples
filled beforehand on the same line and streamed with none lost (``offline fill``: the
optimiser gets the same samples, so its suggestions at the samples not lost must be the
same; the largest difference is printed), and the novice with a normal noise of
``--noise`` (1e-4 of its units, a tenth of a micron in mm) on every sample and none lost
(how much the warm-started optimisation moves for a change of its input that means
nothing: the floor under the dropouts' figure). Target: the stream never stops, the
offline fill gives the same suggestions, and the distance after a burst stays a small part
of the change.

    python benchmarks/bench_stream_lost.py [--bursts 3,8,15] [--every 2] [--steps 40]
        [--model DIR --expert E.csv --novice N.csv]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from _machine import cpu_model
from bench_stream import describe, load_saved, setup
from surgpath.feedback.sinks import MemorySink
from surgpath.feedback.sources import ReplaySource
from surgpath.feedback.stream import StreamConfig, SuggestionEngine, run_stream
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.online import OnlineConstructor


def stream(guide, reference, novice, steps: int) -> tuple[list[dict], dict]:
    """Stream ``novice`` (its NaN rows lost samples) inline; its messages and summary."""
    cons = OnlineConstructor(guide, reference, novice, config=ConstructionConfig(steps=steps))
    engine = SuggestionEngine(cons, mode="inline", note=lambda m: None)
    mem = MemorySink()
    src = ReplaySource(novice, guide.channels)
    summary = run_stream(src, engine, [mem], novice.rate, novice.units, StreamConfig(lookahead=3))
    return [json.loads(x) for x in mem.lines], summary.to_dict()


def positions(msgs: list[dict], channels) -> np.ndarray:
    """The messages' suggested positions (NaN for a lost sample's)."""
    return np.array(
        [
            [m["suggested"][c] for c in channels] if m["suggested"] else [np.nan] * len(channels)
            for m in msgs
        ]
    )


def with_bursts(novice, channels, burst: int, every_s: float):
    """``novice`` with ``burst`` lost samples starting every ``every_s`` seconds (from 1 s)."""
    data = novice.data.copy()
    cols = [novice.channels.index(c) for c in channels]
    step = max(burst + 1, round(every_s * novice.rate))
    starts = np.arange(round(novice.rate), novice.n_samples - burst, step)
    for a in starts:
        data[a : a + burst, cols] = np.nan
    return novice.replace(data=data), starts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--bursts", default="3,8,15", help="lost samples per burst (comma-separated)")
    ap.add_argument("--every", type=float, default=2.0, help="seconds between bursts")
    ap.add_argument("--steps", type=int, default=40, help="Adam steps per update (default 40)")
    ap.add_argument("--model", help="a saved guide folder (default: train a small one here)")
    ap.add_argument("--expert", help="with --model: the expert CSV of the reference")
    ap.add_argument("--novice", help="with --model: the novice CSV streamed")
    ap.add_argument("--noise", type=float, default=1e-4, help="the noise control's sd")
    ap.add_argument("--json", default=None, help="write the results JSON here")
    args = ap.parse_args()
    bursts = [int(v) for v in args.bursts.split(",")]
    t0 = time.perf_counter()
    if args.model:
        guide, reference, novice, _ = load_saved(args.model, args.expert, args.novice)
    else:
        guide, reference, novice, _ = setup()
    ch = guide.channels
    base_msgs, base_sum = stream(guide, reference, novice, args.steps)
    base = np.array([[m["suggested"][c] for c in ch] for m in base_msgs])
    trainee = novice.select(ch).data
    change = float(np.linalg.norm(base - trainee, axis=1).mean())
    noisy = novice.replace(
        data=novice.data + np.random.default_rng(0).normal(0, args.noise, novice.data.shape)
    )
    noise_msgs, _ = stream(guide, reference, noisy, args.steps)
    noise_d = np.linalg.norm(positions(noise_msgs, ch) - base, axis=1)
    print(
        f"CPU: {cpu_model()}; guide {describe(guide)}; novice {novice.n_samples} samples at "
        f"{novice.rate:g} Hz ({novice.units}); {args.steps} steps an update, inline"
    )
    print(
        f"baseline (no sample lost): {base_sum['engine']['updates']} updates; the suggestion "
        f"is {change:.4g} {novice.units} from the trainee's samples on average"
    )
    print(
        f"noise control (sd {args.noise:g}, none lost): mean {noise_d.mean():.4g}, p95 "
        f"{np.percentile(noise_d, 95):.4g}, max {noise_d.max():.4g} from the baseline"
    )
    print(
        f"{'burst':>6s}{'lost %':>8s}{'messages':>10s}{'updates':>9s}{'mean':>10s}{'p95':>10s}"
        f"{'max':>10s}{'1 s after':>11s}{'ratio':>8s}{'offline fill':>14s}"
    )
    rows = []
    for k in bursts:
        gappy, starts = with_bursts(novice, ch, k, args.every)
        msgs, summ = stream(guide, reference, gappy, args.steps)
        kept = np.array([m["state"] != "lost" for m in msgs])
        got = positions(msgs, ch)
        dist = np.linalg.norm(got - base, axis=1)
        filled_msgs, _ = stream(guide, reference, gappy.linear_gap_fill(), args.steps)
        offline = float(np.abs(positions(filled_msgs, ch)[kept] - got[kept]).max())
        after = np.zeros(len(msgs), bool)
        for a in starts:
            after[a + k : a + k + round(novice.rate)] = True
        d_kept, d_after = dist[kept], dist[after & kept]
        row = {
            "burst": k,
            "lost_share": float(1 - kept.mean()),
            "messages": len(msgs),
            "samples": novice.n_samples,
            "updates": summ["engine"]["updates"],
            "lost_samples": summ["lost_samples"],
            "filled_samples": summ["filled_samples"],
            "mean": float(d_kept.mean()),
            "p95": float(np.percentile(d_kept, 95)),
            "max": float(d_kept.max()),
            "after_mean": float(d_after.mean()),
            "baseline_change_mean": change,
            "offline_fill_max_difference": offline,
            "noise_control_mean": float(noise_d.mean()),
        }
        rows.append(row)
        print(
            f"{k:6d}{100 * row['lost_share']:7.1f}%{row['messages']:>5d}/{novice.n_samples:<4d}"
            f"{row['updates']:9d}{row['mean']:10.4g}{row['p95']:10.4g}{row['max']:10.4g}"
            f"{row['after_mean']:11.4g}{row['after_mean'] / change:8.2f}{offline:14.3g}"
        )
    print(
        "distances: the suggested positions with dropouts against the baseline's, over the "
        "samples not lost (1 s after: the second after each burst); ratio = 1 s after / the "
        f"baseline's mean change. total {time.perf_counter() - t0:.0f} s"
    )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(
                {
                    "cpu": cpu_model(),
                    "rows": rows,
                    "baseline_updates": base_sum["engine"]["updates"],
                },
                fh,
                indent=2,
            )


if __name__ == "__main__":
    main()
