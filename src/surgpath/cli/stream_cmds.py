"""``surgpath stream``: the live suggestion stream for a display or a haptic device."""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from surgpath.cli import Registry
from surgpath.cli.common import (
    CONSTRUCTION_OPTIONS,
    add_teacher_arguments,
    print_json,
    said_with_options,
)
from surgpath.errors import SurgpathInputError

STREAM_EPILOG = """\
what it sends: one JSON object a line (a datagram with --udp), version "v": 1, "kind":
"sample", per trainee sample: "index", "t", "units" (of the positions), "trainee" (latest
position), "suggested" (suggested position for t), "velocity" (suggested, units/s),
"deviation" / "deviation_norm" (suggested - trainee), "lookahead" (the next points at t + k *
"lookahead_dt", extrapolated from the suggested curve), "state" (warmup | optimised | held),
"age" (samples since the last optimised sample), "update" / "update_start" / "update_end"
(the latest finished update: its number and the samples it optimised), "skill_level" /
"suggested_skill_level" (guide's expert probability of the latest span), "over_range"
(shares, 0 to 1, of that span's samples over the expert speed and acceleration range and
outside the region: "speed", "accel", "region", and "trainee_*" for the trainee's samples),
"latency_ms" (sample arrival to message ready). Before the first update "update" is 0 and
the update's samples, the skill levels and "over_range" are null.

lost samples: a sample without a position (a --stdin line with null in every channel,
{"t": 2.1, "x": null, "y": null}, when the device or tracker lost the instrument; a
--novice row with empty cells, as `surgpath track` writes a lost frame) gets a message of
"state" "lost" with "trainee", "suggested", "velocity", "deviation" and "deviation_norm"
null, an empty "lookahead" and no haptic ticks (ticks still due are superseded). The
stream goes on; when the next sample comes, the lost ones are filled on the straight line
between the samples around them for the optimiser (those before the first sample take its
position), so it keeps one regular run of samples. The summary counts "lost_samples" and
"filled_samples".

how it works: the latest --span samples are re-optimised every --hop samples (warm-started,
--steps Adam steps each). An update takes longer than a sample period, so with
--updates background (the default for --realtime and --stdin) it runs beside the stream and
every message uses the latest finished update (the correction at its end is held for newer
samples); --updates inline (the default for fast replay) is deterministic but late on the
update samples.

--haptic-rate HZ (e.g. 500 or 1000) for impedance-controlled devices: after each sample,
ceil(HZ / rate) "kind": "haptic" messages, "tick" j = 0, 1, ... at "t" + j / HZ, with the
sample's "index" and "suggested" and "velocity" from the cubic spline through the suggested
point and its look-ahead (sent at their own times for real-time and live input; a new sample
supersedes ticks still due).

where it goes (several at once are fine; default --stdout): --stdout (a reader too slow
for the stream loses messages: a note when that starts, counts in the summary; at the end
it gets at most 2 s for what is still queued, the rest is counted "unsent"), --out
FILE.jsonl (every message; written atomically, complete when the stream stops; a failed or
interrupted start leaves an existing file as it was; the summary goes beside it as
FILE.json; an existing file is replaced only when it is an earlier stream's, never an input,
its sidecar or a dataset's trial), --udp HOST:PORT (fire-and-forget; a
look-ahead too long for one datagram is refused), --tcp [HOST:]PORT (a server; any number
of clients; a client for whom a message has waited over --tcp-max-lag seconds, default 1,
is dropped with a note on stderr and a reset; what its own socket had received by then, it
still reads, so a display should read promptly or keep a small receive buffer). Hosts
default to 127.0.0.1; nothing ever waits for a consumer. Stops at the end of the input,
after --max-seconds, or on Ctrl-C or SIGTERM, then prints latency statistics on stderr (or,
with --json, one summary object on stdout).

live input (--stdin): one JSON object a line, {"t": 0.033, "x": 1.2, "y": -0.4}, with the
model's channels and strictly increasing t (seconds), at the stream's rate: --rate HZ, by
default the (first) expert's sampling rate, or with --reference the reference's (the
model's); checked: the median spacing of each 16 samples must be within 20 % of it (so
--rate must be the device's: 30 Hz samples given as --rate 25 pass). A
--novice CSV streams at its own rate (--rate is refused with it). A --novice shorter than
--span gets no update: it is streamed unchanged (the trainee's own path as the suggestion,
state "warmup").

the stream's rate and the model's: a stream at another rate than the model's (a trainee
tracked in a 25 fps video, a model trained at 30 Hz) keeps its own samples: "index", "t",
"lookahead_dt", the haptic ticks, the latency against the sample period, --span and --hop
(stream samples; their defaults span two model windows and hop half of one in time) are
all the stream's. Each update resamples its window to the model's rate, constructs the
suggestion there and brings only its change back onto the window's samples (as `surgpath
suggest`); the skill levels are the model's of the window resampled. A stream under half
the model's rate is refused (the model would read a band it does not hold), and so is a
--novice whose times are not one regular run (rows dropped).

examples:
  surgpath stream models/guide --expert E.csv --novice N.csv --realtime --stdout
  surgpath stream models/guide --expert E.csv --novice N.csv --realtime --tcp 9000
  my_tracker | surgpath stream models/guide --expert E.csv --stdin --udp 127.0.0.1:9001 \\
      --haptic-rate 1000
  surgpath stream models/guide --expert E.csv --novice N.csv --out run.jsonl --json
  my_tracker_25fps | surgpath stream models/guide --expert E.csv --stdin --rate 25 --stdout
  surgpath stream models/guide --reference refs/experts --novice N.csv --stdout
"""


def register(reg: Registry) -> None:
    """Add ``surgpath stream``: the live suggestion, sample by sample, to displays or devices.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the command is added to it.
    """
    p = reg.command(
        "stream",
        help="stream the suggestion live, sample by sample (display / haptic device)",
        epilog=STREAM_EPILOG,
    )
    p.add_argument("model", metavar="MODEL_DIR", help="the guide skill model folder")
    add_teacher_arguments(p)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--novice", metavar="N.csv", help="replay this trainee trajectory CSV")
    src.add_argument("--stdin", action="store_true", help="read JSON-line samples from stdin")
    p.add_argument(
        "--rate",
        type=float,
        metavar="HZ",
        help="with --stdin: the samples' rate (default: the expert's, or the reference's); "
        "not under half the model's",
    )
    p.add_argument("--ratio", type=float, default=5.0, help="b/a (default 5)")
    p.add_argument("--realtime", action="store_true", help="replay --novice at its own pace")
    p.add_argument("--speed", type=float, help="--realtime speed factor (default 1)")
    p.add_argument("--stdout", action="store_true", help="JSON lines on stdout (default)")
    p.add_argument("--out", metavar="FILE.jsonl", help="JSON lines into a file")
    p.add_argument("--udp", metavar="HOST:PORT", action="append", help="datagrams to HOST:PORT")
    p.add_argument("--tcp", metavar="[HOST:]PORT", help="serve clients on PORT (0: any free)")
    p.add_argument(
        "--wait-clients",
        type=int,
        default=0,
        metavar="N",
        help="with --tcp: wait for N clients before streaming",
    )
    p.add_argument(
        "--tcp-max-lag",
        type=float,
        default=1.0,
        metavar="S",
        help="with --tcp: drop a client for whom a message has waited S seconds (default 1)",
    )
    p.add_argument("--haptic-rate", type=float, metavar="HZ", help="also resample at HZ")
    p.add_argument("--lookahead", type=int, default=5, help="look-ahead points (default 5)")
    p.add_argument("--max-seconds", type=float, metavar="S", help="stop after S seconds")
    p.add_argument("--steps", type=int, default=40, help="Adam steps per update (default 40, >= 1)")
    p.add_argument("--span", type=int, help="samples re-optimised (default 2 model windows)")
    p.add_argument("--hop", type=int, help="samples between updates (default half a window)")
    p.add_argument(
        "--updates",
        choices=("background", "inline"),
        help="where updates run (default: background for --realtime/--stdin, else inline)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the optimiser's offsets")
    p.add_argument("--json", action="store_true", help="print one summary object on stdout")
    p.set_defaults(func=run_stream_cmd)


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM stops the stream as cleanly as Ctrl-C does (main thread only)."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (embedded use)
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _udp_message_bytes(channels: tuple[str, ...], units: str, lookahead: int) -> tuple[int, int]:
    """Estimated largest sample message (bytes) and bytes per look-ahead point.

    Every number is given a long float text (19 characters, as ``-1234.5678901234567``),
    more than most positions take, so the estimate errs on the large side.
    """
    import json

    from surgpath.feedback import SAMPLE_KEYS

    num = -1234.5678901234567
    point = {c: num for c in channels}
    msg: dict[str, Any] = {k: num for k in SAMPLE_KEYS}
    msg.update(
        kind="sample",
        units=units,
        state="optimised",
        trainee=point,
        suggested=point,
        velocity=point,
        deviation=point,
        over_range={
            k: num
            for k in (
                "speed",
                "accel",
                "region",
                "trainee_speed",
                "trainee_accel",
                "trainee_region",
            )
        },
    )

    def size(n: int) -> int:
        msg["lookahead"] = [point] * n
        return len(json.dumps(msg, separators=(",", ":")).encode("utf-8"))

    return size(lookahead), size(1) - size(0) + 1


def _check_novice(novice: Any, expert: Any, channels: tuple[str, ...], path: str) -> None:
    """The novice CSV against one expert (:func:`~surgpath.transfer.reference.check_same_kind`:
    channels, rate and units, naming the novice's file)."""
    from surgpath.transfer.reference import check_same_kind

    check_same_kind(novice.with_meta(path=novice.meta.get("path") or path), expert, channels)


def _inputs(args: argparse.Namespace) -> list[tuple[str, str]]:
    """The stream's input files, with their sidecars, that ``--out`` must not replace."""
    from surgpath.trajectory import sidecar_path

    files = [(args.novice, "the novice trajectory")] if args.novice else []
    files += [(e, "an expert trajectory") for e in args.expert or []]
    return [
        item
        for path, what in files
        for item in ((path, what), (str(sidecar_path(path)), f"the sidecar of {what}"))
    ]


def _release(sinks: list[Any], engine: Any) -> None:
    """Undo a start that failed or was interrupted: nothing is delivered, nothing replaced."""
    if engine is not None:
        engine.close()
    for s in sinks:
        with contextlib.suppress(OSError, SurgpathInputError):
            getattr(s, "abort", s.close)()


def run_stream_cmd(args: argparse.Namespace) -> int:
    """Load model and reference, open the sinks, stream, report latency.

    Every option is checked, and a saved reference against the model and the novice,
    before the first sink opens. Once sinks are open, a failure or an interrupt before
    streaming starts aborts them, so an existing ``--out`` is not replaced.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``model``, ``--expert`` or ``--reference``, ``--novice`` or
        ``--stdin`` (with ``--rate``), the sinks (``--stdout``, ``--out``, ``--udp``, ``--tcp`` with
        ``--wait-clients`` and ``--tcp-max-lag``), the stream and construction options
        (``--ratio``, ``--realtime``, ``--speed``, ``--haptic-rate``, ``--lookahead``,
        ``--max-seconds``, ``--steps``, ``--span``, ``--hop``, ``--updates``, ``--seed``)
        and ``--json``.

    Returns
    -------
    int
        The exit code, 0. The summary goes to stderr as text, or to stdout with ``--json``,
        and beside ``--out`` as ``<stem>.json``.

    Raises
    ------
    SurgpathInputError
        When options conflict (e.g. ``--json`` with messages on stdout, ``--speed``
        without ``--realtime``), a value is out of range (``--seed -1``,
        ``--wait-clients -1``, ``--haptic-rate 1e308``), ``--out`` or its summary would
        replace a file that is not an earlier stream's output, an expert is shorter than one
        model window, the novice or reference does not match, the stream is under half the
        model's rate (``--rate``, or the novice's), a novice at another rate than the model's
        has times that are not one regular run, or a UDP message with the chosen look-ahead
        would exceed a datagram.

    Notes
    -----
    The stream's rate is the novice's (``--novice``), else ``--rate``, else the first
    expert's, else the saved reference's; a stream at another rate than the model's is
    resampled to it at every update, its messages stay at its own rate
    (:class:`~surgpath.transfer.online.OnlineConstructor`).
    """
    import torch

    from surgpath.data.synthetic import check_seed
    from surgpath.feedback.sinks import (
        STREAM_SUMMARY_FORMAT,
        FileSink,
        TcpServerSink,
        TextStreamSink,
        UdpSink,
        check_stream_outputs,
        parse_host_port,
        stderr_note,
        stream_summary_path,
    )
    from surgpath.feedback.sources import JsonLinesSource, ReplaySource
    from surgpath.feedback.stream import StreamConfig, SuggestionEngine, run_stream
    from surgpath.io_utils import atomic_write_json, library_versions
    from surgpath.skill.store import load_model
    from surgpath.trajectory import read_trajectory
    from surgpath.transfer.construct import ConstructionConfig
    from surgpath.transfer.guide import as_guide
    from surgpath.transfer.online import OnlineConstructor
    from surgpath.transfer.rates import at_rate, same_rate
    from surgpath.transfer.reference import ExpertReference, build_reference, check_same_kind

    torch.set_num_threads(1)  # small networks: one thread is fastest and robust to load
    want_stdout = args.stdout or not (args.out is not None or args.udp or args.tcp)
    if args.json and want_stdout:
        raise SurgpathInputError(
            "--json prints the summary on stdout: send the messages to --out, --udp or --tcp"
        )
    if args.out is not None:  # the messages and the summary beside them: nothing else replaced
        check_stream_outputs(args.out, _inputs(args))
    if args.stdin and args.realtime:
        raise SurgpathInputError("--realtime replays --novice; --stdin is live already")
    if args.speed is not None and not args.realtime:
        raise SurgpathInputError("--speed sets the pace of --realtime; add --realtime")
    if args.rate is not None:
        if not args.stdin:
            raise SurgpathInputError(
                "--rate sets the rate of --stdin samples; a --novice CSV streams at its own"
            )
        if not (math.isfinite(args.rate) and args.rate > 0):
            raise SurgpathInputError(f"--rate must be a positive number of Hz, got {args.rate:g}")
    check_seed(args.seed, "--seed")
    if args.steps < 1:
        raise SurgpathInputError(
            f"--steps must be at least 1, got {args.steps} (no step would stream an "
            "unoptimised suggestion)"
        )
    if args.wait_clients < 0:
        raise SurgpathInputError(
            f"--wait-clients must be 0 or more (tcp clients to wait for), got {args.wait_clients}"
        )
    if args.wait_clients and not args.tcp:
        raise SurgpathInputError("--wait-clients needs --tcp")
    if not (args.tcp_max_lag > 0 and args.tcp_max_lag < float("inf")):
        raise SurgpathInputError(f"--tcp-max-lag must be positive, got {args.tcp_max_lag}")
    udp = [parse_host_port(u) for u in args.udp or []]
    tcp = parse_host_port(args.tcp, allow_zero=True) if args.tcp else None
    cfg = StreamConfig(
        lookahead=args.lookahead, haptic_rate=args.haptic_rate, max_seconds=args.max_seconds
    )

    guide = as_guide(load_model(args.model))
    # a saved reference is checked against the model and the novice here, before any sink
    # opens (every update would refuse it too, but only once the stream had started)
    saved = ExpertReference.load(args.reference) if args.reference else None
    if saved is not None:
        saved.check_compatible(guide)
    experts = [read_trajectory(e) for e in args.expert or []]
    # at another rate than the model's an expert is resampled to it (as build_reference does)
    experts_m = [at_rate(e, guide.rate, "expert") for e in experts]
    from surgpath.cli.common import note_slow_experts

    note_slow_experts(experts, guide.rate)
    for path, e, own in zip(args.expert or [], experts_m, experts, strict=True):
        if e.n_samples < guide.window:
            at = "" if e is own else f" at the model's {e.rate:g} Hz"
            raise SurgpathInputError(
                f"expert path of {e.n_samples} samples{at} is shorter than one model window "
                f"({guide.window})",
                path=path,
            )
    if args.novice:
        # gap rows (a tracked path's lost frames) are streamed as lost samples
        novice = read_trajectory(args.novice, allow_nan=True)
        # the stream's rate is the novice's: checked here as each update will meet it, at
        # the model's rate (not from under half of it, one regular run of times; its lost
        # samples filled as the stream fills them)
        named = (
            novice.select(guide.channels)
            .linear_gap_fill()
            .with_meta(path=novice.meta.get("path") or args.novice)
        )
        at_model = at_rate(named, guide.rate, "novice")
        for e in experts_m:
            _check_novice(at_model, e, guide.channels, args.novice)
        if saved is not None:
            saved.check_novice(at_model)
        template = novice
        speed = 1.0 if args.speed is None else args.speed
        source: Any = ReplaySource(novice, guide.channels, realtime=args.realtime, speed=speed)
    else:
        for e in experts:
            check_same_kind(e, e, guide.channels)
        template = (
            saved.template("stdin")
            if saved is not None
            else experts[0].with_meta(label=None, trial_id="stdin")
        )
        if args.rate is not None and not same_rate(args.rate, template.rate):
            template = template.replace(rate=float(args.rate), times=None)
        given = args.rate is not None
        source = JsonLinesSource(
            sys.stdin,
            guide.channels,
            rate=template.rate,
            rate_from="--rate is" if given else "the expert is sampled at",
            advice="" if given else "; or give their rate with --rate HZ",
        )
    if udp:
        size, per_point = _udp_message_bytes(guide.channels, template.units, cfg.lookahead)
        if size > UdpSink.MAX_DATAGRAM:
            most = max(0, cfg.lookahead - -(-(size - UdpSink.MAX_DATAGRAM) // per_point))
            raise SurgpathInputError(
                f"with --lookahead {cfg.lookahead} a message takes up to about {size} bytes, "
                f"over the {UdpSink.MAX_DATAGRAM}-byte UDP datagram limit: use --lookahead "
                f"{most} or fewer with --udp, or --tcp"
            )
    reference = saved if saved is not None else build_reference(guide, experts_m)
    try:
        construction = ConstructionConfig(ratio=args.ratio, steps=args.steps, seed=args.seed)
        constructor = OnlineConstructor(
            guide, reference, template, span=args.span, hop=args.hop, config=construction
        )
    except SurgpathInputError as err:  # the library names its fields: say the options
        raise said_with_options(err, CONSTRUCTION_OPTIONS) from None
    if constructor.resampled:
        stderr_note(
            f"the stream at {constructor.rate:g} Hz is resampled to the model's "
            f"{constructor.model_rate:g} Hz at each update (span {constructor.span} samples, "
            f"{constructor.model_samples(constructor.span)} at {constructor.model_rate:g} Hz); "
            f"the messages stay at {constructor.rate:g} Hz"
        )
    if args.novice and template.n_samples < constructor.span:
        stderr_note(
            f"the trainee path has {template.n_samples} samples, fewer than the span "
            f"{constructor.span}: no update will run (the suggestion stays the trainee's path)"
        )
    mode = args.updates or ("background" if (args.realtime or args.stdin) else "inline")
    # a scratch update before the first sample, so the first real one is not the slowest;
    # with a saved reference and no recorded path (--stdin) there is nothing to warm up on
    # (the recorded path with its lost samples filled, as the stream fills them)
    warm = experts or ([named] if args.novice else [])
    longest = max(warm, key=lambda e: e.n_samples, default=None)

    # from the first sink on, every way out (an error, Ctrl-C, SIGTERM) either streams and
    # closes the sinks (run_stream) or aborts them: an existing --out is never replaced by
    # a run that did not stream
    with _sigterm_as_interrupt():
        sinks: list[Any] = []
        engine = None
        try:
            if want_stdout:
                sinks.append(TextStreamSink(sys.stdout))
            if args.out is not None:
                sinks.append(FileSink(args.out))
            sinks.extend(UdpSink(h, p) for h, p in udp)
            server = None
            if tcp is not None:
                server = TcpServerSink(tcp[0], tcp[1], max_lag=args.tcp_max_lag)
                sinks.append(server)
                stderr_note(f"streaming on tcp {server.address[0]}:{server.address[1]}")
            engine = SuggestionEngine(constructor, mode=mode)
            if longest is not None and longest.n_samples >= constructor.span:
                engine.warm_up(longest.select(guide.channels).data)
            if server is not None and args.wait_clients:
                stderr_note(f"waiting for {args.wait_clients} tcp client(s)")
                server.wait_for_clients(args.wait_clients)
        except BaseException:
            _release(sinks, engine)
            raise
        summary = run_stream(
            source, engine, sinks, rate=template.rate, units=template.units, config=cfg
        )
    out = {"format": STREAM_SUMMARY_FORMAT, **summary.to_dict()}
    out["parameters"] = {
        "model": str(Path(args.model).resolve()),
        "experts": [str(Path(e).resolve()) for e in args.expert or []],
        "expert_reference": str(Path(args.reference).resolve()) if args.reference else None,
        "novice": str(Path(args.novice).resolve()) if args.novice else None,
        "source": "stdin" if args.stdin else ("realtime replay" if args.realtime else "replay"),
        "construction": construction.to_dict(),
        "span": constructor.span,
        "hop": constructor.hop,
        "updates": mode,
        "lookahead": cfg.lookahead,
        "haptic_rate": cfg.haptic_rate,
        "max_seconds": cfg.max_seconds,
        "tcp_max_lag": args.tcp_max_lag if tcp is not None else None,
    }
    if constructor.resampled:  # as a suggestion's provenance records it
        out["parameters"]["resampled"] = {
            "stream_rate_hz": constructor.rate,
            "model_rate_hz": constructor.model_rate,
        }
    out["versions"] = library_versions()
    if args.out is not None:
        atomic_write_json(stream_summary_path(args.out), out)
    if args.json:
        print_json(out)
    else:
        print(summary.text(), file=sys.stderr)
    return 0
