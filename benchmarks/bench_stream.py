"""Latency and throughput of the live suggestion stream (``surgpath stream``'s engine).

A small guide model (FFT-CNN, window 64) is trained here on synthetic capsulorhexis trials;
a 60 s novice trial at 30 Hz is streamed to a UDP receiver on 127.0.0.1:

1. real time (paced at 30 Hz), updates in the background (the default for live input);
2. as fast as possible, background updates (the message pipeline's throughput);
3. as fast as possible, updates inline (the baseline design: updates inside the stream);
4. real time for 15 s with ``haptic_rate = 1000`` (tick timing against its schedule).

Figures: per-sample latency (arrival to message ready, and to handed to the sink) median /
p95 / max, their ratio to the 33.3 ms sample period (the real-time budget), achieved
throughput, suggestion age (samples between the newest optimised sample and the message)
and update times. Run: ``python benchmarks/bench_stream.py`` (about 2 minutes).

With a saved guide, ``python benchmarks/bench_stream.py --model DIR --expert E.csv --novice
N.csv`` streams that novice through that model instead (e.g. the demo's three-network
window-128 guide, ``surgpath demo --quick``: its updates are slower, its suggestions older);
``--cases 1,3`` runs only some of the cases. ``--rate 25`` streams the same novice motion
resampled to 25 Hz (a PAL video's rate; :func:`surgpath.skill.skillmodel.resample`)
through the 30 Hz guide: every update then resamples its window to 30 Hz and back, and the
budget is the 40 ms period.

Target: the per-sample latency below the 33.3 ms sample period in real time (case 1), i.e.
a ratio to the period under 1; the ratio is printed for every case.
"""

from __future__ import annotations

import argparse
import socket
import threading
import time

import numpy as np
import torch

from _machine import cpu_model
from surgpath.data.synthetic import generate_trial
from surgpath.feedback.sinks import UdpSink
from surgpath.feedback.sources import ReplaySource
from surgpath.feedback.stream import StreamConfig, SuggestionEngine, run_stream
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.skillmodel import resample
from surgpath.skill.train import train_model
from surgpath.trajectory import Trajectory
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.guide import as_guide
from surgpath.transfer.online import OnlineConstructor
from surgpath.transfer.reference import build_reference

RATE = 30.0
SECONDS = 60.0


class Receiver:
    """A UDP receiver thread on loopback counting datagrams."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.5)
        self.port = self.sock.getsockname()[1]
        self.count = 0
        self.stamps: list[tuple[float, bytes]] = []
        self._stop = False
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop:
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            self.count += 1
            if b'"haptic"' in data:
                self.stamps.append((time.perf_counter(), data))

    def close(self) -> None:
        time.sleep(0.3)
        self._stop = True
        self._t.join()
        self.sock.close()


class TimedUdp(UdpSink):
    """UDP sink that records when each haptic tick was handed over."""

    def __init__(self, port: int) -> None:
        super().__init__("127.0.0.1", port)
        self.tick_times: list[float] = []

    def send(self, line: str) -> None:
        if '"kind":"haptic"' in line:
            self.tick_times.append(time.perf_counter())
        super().send(line)


def setup():
    torch.set_num_threads(1)
    trials = [generate_trial(s, seed=sd) for sd in range(5) for s in (0.05, 0.95)]
    model = train_model(
        trials,
        np.array([0, 1] * 5),
        SkillNetConfig(window=64, widths=(8, 8), latent=16),
        train_config=TrainConfig(epochs=3, val_fraction=0.0),
    )
    guide = as_guide(model)
    expert = generate_trial(0.95, seed=101)
    n_needed = int(SECONDS * RATE)
    seed = 200
    while (novice := generate_trial(0.05, seed=seed, rate=RATE)).n_samples < n_needed:
        seed += 1
    return guide, build_reference(guide, [expert]), novice.slice(0, n_needed), expert


def run(guide, reference, novice, expert, *, realtime, mode, seconds=None, haptic=None):
    cons = OnlineConstructor(guide, reference, novice, config=ConstructionConfig(steps=40))
    engine = SuggestionEngine(cons, mode=mode, note=lambda m: None)
    engine.warm_up(expert.select(guide.channels).data)
    rx = Receiver()
    sink = TimedUdp(rx.port)
    cfg = StreamConfig(haptic_rate=haptic, max_seconds=seconds)
    src = ReplaySource(novice, guide.channels, realtime=realtime)
    summary = run_stream(src, engine, [sink], novice.rate, novice.units, cfg)
    rx.close()
    return summary.to_dict(), rx, sink


def at_rate(novice, rate: float | None):
    """The novice's motion at ``rate`` Hz (itself when None or its own rate)."""
    if rate is None or rate == novice.rate:
        return novice
    data = resample(novice.data, novice.rate, rate)
    return Trajectory(data, novice.channels, rate, units=novice.units, meta=dict(novice.meta))


def _f(x, spec: str = ".3f") -> str:
    return "-" if x is None else format(x, spec)


def fmt(d, rx) -> str:
    lat, dl, age, e = d["latency_ms"], d["delivered_ms"], d["suggestion_age_samples"], d["engine"]
    period = d["sample_period_ms"]
    return (
        f"  samples {d['samples']} in {d['wall_seconds']:.2f} s: throughput "
        f"{d['throughput_hz']:.1f} samples/s ({d['throughput_hz'] / d['sample_rate_hz']:.2f}x "
        "real time)\n"
        f"  latency ms: median {lat['median']:.3f}, p95 {lat['p95']:.3f}, max {lat['max']:.3f}"
        f"  -> ratio to the {period:.1f} ms period: median {lat['median'] / period:.4f}, "
        f"p95 {lat['p95'] / period:.4f}, max {lat['max'] / period:.3f}\n"
        f"  delivered ms (after the UDP send): median {dl['median']:.3f}, p95 {dl['p95']:.3f}, "
        f"max {dl['max']:.3f}\n"
        f"  updates: {e['updates']} (median {_f(e['update_seconds_median'])} s, max "
        f"{_f(e['update_seconds_max'])} s); suggestion age median {age['median']} samples, "
        f"p95 {age['p95']}; states {d['states']}\n"
        f"  UDP datagrams received {rx.count} of {d['messages']} sent"
    )


def load_saved(model_dir: str, expert_csv: str, novice_csv: str):
    """A saved guide and recorded trials (the novice cut to :data:`SECONDS`)."""
    from surgpath.skill.store import load_model
    from surgpath.trajectory import read_trajectory

    torch.set_num_threads(1)
    guide = as_guide(load_model(model_dir))
    expert, novice = read_trajectory(expert_csv), read_trajectory(novice_csv)
    novice = novice.slice(0, min(novice.n_samples, int(SECONDS * novice.rate)))
    return guide, build_reference(guide, [expert]), novice, expert


def describe(guide) -> str:
    cfg = getattr(getattr(guide, "model", None), "config", None)
    if cfg is None:
        return f"window {guide.window}"
    return (
        f"{cfg.arch} window {cfg.window}, widths {'-'.join(map(str, cfg.widths))}, "
        f"{getattr(cfg, 'members', 1)} network(s)"
    )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--model", help="a saved guide folder (default: train a small one here)")
    ap.add_argument("--expert", help="with --model: the expert CSV of the reference")
    ap.add_argument("--novice", help="with --model: the novice CSV streamed")
    ap.add_argument("--cases", default="1,2,3,4", help="which cases to run (default all)")
    ap.add_argument(
        "--rate",
        type=float,
        help="stream the novice's motion resampled to this rate in Hz (e.g. 25: a PAL "
        "video's) through the guide; default its own rate",
    )
    args = ap.parse_args(argv)
    if args.model and not (args.expert and args.novice):
        ap.error("--model needs --expert and --novice")
    cases = {int(c) for c in args.cases.split(",")}
    model = cpu_model()
    t0 = time.perf_counter()
    if args.model:
        guide, reference, novice, expert = load_saved(args.model, args.expert, args.novice)
    else:
        guide, reference, novice, expert = setup()
    novice = at_rate(novice, args.rate)
    setup_s = time.perf_counter() - t0
    print(f"machine: {model}; torch {torch.__version__}, 1 thread; setup {setup_s:.1f} s")
    cons = OnlineConstructor(guide, reference, novice, config=ConstructionConfig(steps=40))
    resampled = (
        f" (resampled to the guide's {cons.model_rate:g} Hz at each update: "
        f"{cons.model_samples(cons.span)} samples)"
        if cons.resampled
        else ""
    )
    print(
        f"model: {args.model or 'trained here'}: {describe(guide)}; novice {novice.n_samples} "
        f"samples at {novice.rate:g} Hz ({novice.duration:.1f} s); span {cons.span}{resampled}, "
        f"hop {cons.hop}, 40 Adam steps/update"
    )
    period_ms = 1000.0 / novice.rate
    print(f"baseline: the real-time budget, one sample period ({period_ms:.1f} ms)")
    if 1 in cases:
        d, rx, _ = run(guide, reference, novice, expert, realtime=True, mode="background")
        print("1. real time, background updates:\n" + fmt(d, rx))
    if 2 in cases:
        d, rx, _ = run(guide, reference, novice, expert, realtime=False, mode="background")
        print("2. as fast as possible, background updates:\n" + fmt(d, rx))
    if 3 in cases:
        d, rx, _ = run(guide, reference, novice, expert, realtime=False, mode="inline")
        print("3. as fast as possible, inline updates (baseline design):\n" + fmt(d, rx))
    if 4 not in cases:
        return
    d, rx, sink = run(
        guide,
        reference,
        novice,
        expert,
        realtime=True,
        mode="background",
        seconds=15.0,
        haptic=1000.0,
    )
    ticks = np.diff(np.asarray(sink.tick_times)) * 1000.0
    print("4. real time, haptic 1000 Hz, 15 s:\n" + fmt(d, rx))
    print(
        f"  haptic ticks sent {d['haptic_messages']}, superseded {d['haptic_superseded']}; "
        f"interval between ticks ms: median {np.median(ticks):.3f}, p95 "
        f"{np.percentile(ticks, 95):.3f}, max {ticks.max():.3f} (schedule 1.000)"
    )


if __name__ == "__main__":
    main()
