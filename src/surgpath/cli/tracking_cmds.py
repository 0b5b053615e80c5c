"""``surgpath track`` and ``surgpath track-eval``: thin layers over :mod:`surgpath.tracking`."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from surgpath.cli.common import parse_box, print_json, progress_bar
from surgpath.errors import SurgpathInputError
from surgpath.tracking.kinematics import (
    CORNEAL_DIAMETER_MM,
    MAX_PUPIL_DIAMETER_MM,
    MIN_PUPIL_DIAMETER_MM,
)

#: Tracker names per target, for --help (importing OpenCV to list them would slow every
#: command's start; tests check these against ``trackers_for_target``). The DNN trackers
#: (vit, nano, dasiamrpn) need model files that the command line cannot pass.
TOOL_TRACKERS = "tip, csrt+tip, csrt, kcf, mil, mosse, medianflow, boosting, tld"
PUPIL_TRACKERS = "pupil, csrt, kcf, mil, mosse, medianflow, boosting, tld"
#: ``track-eval``'s default set (:data:`surgpath.tracking.evaluate.DEFAULT_CANDIDATES`,
#: written out for --help as above; a test checks they agree).
EVAL_TOOL_DEFAULT = "tip, csrt+tip, csrt, kcf, mosse, medianflow"
EVAL_PUPIL_DEFAULT = "pupil, csrt, kcf, medianflow"

TRACK_EPILOG = """\
examples:
  # a synthetic video to try it on (+ clip.json, clip.truth.csv, clip.trajectory.csv)
  surgpath synth video clip.mp4 --seconds 10 --seed 0

  # boxes on frame 0 (row 0 of clip.truth.csv), default trackers, trajectory in mm
  surgpath track clip.mp4 --pupil 241,169,255,255 --tool 351,260,40,40 --out clip.tool.csv

  # keep a session file (saved after every change; resumes, keeps corrections)
  surgpath track clip.mp4 --pupil 241,169,255,255 --tool 351,260,40,40 \\
      --session clip.session.json --out clip.tool.csv
  surgpath track clip.mp4 --session clip.session.json --out clip.tool.csv  # re-run from it

  # another tracker for the tool, no reflection removal on it, a 7.5 mm pupil
  surgpath track clip.mp4 --pupil ... --tool ... --tracker kcf --no-tool-reflections \\
      --pupil-diameter-mm 7.5 --out clip.kcf.csv

  # a truncated video (cut short: fewer frames decode than it declares): its frames that do
  surgpath track cut.mp4 --pupil ... --tool ... --allow-truncated --out cut.tool.csv

  # fill the frames lost for up to half a second (the light blinked, a reflection), from
  # the session as it is: --no-track writes its trajectory without tracking again (also
  # after corrections in the desktop tool, or for other --units)
  surgpath track clip.mp4 --session clip.session.json --no-track --fill-gaps \\
      --max-gap-s 0.5 --out clip.tool.csv

--out: the CSV and its sidecar <out stem>.json must not be the video, the session or a file
synth video wrote beside the video (<stem>.json, <stem>.truth.csv, <stem>.trajectory.csv):
--out clip.csv would write clip.json over clip.mp4's sidecar, and is refused. Nor a trial a
dataset's manifest.csv lists; an existing CSV (or sidecar) is replaced only when it is an
earlier tracked trajectory (its sidecar says so), never another file.

boxes: X,Y,W,H in pixels, X,Y the top-left corner, inside the frame (a value that starts
with a minus sign needs "=", as --pupil=-5,10,40,40, and is then refused as outside).

scale: x, y = (tool centre - pupil centre) / pupil box size * the pupil diameter. The
pupil locator keeps the size of the box you give, so that box sets the mm scale 1:1: draw
it on the pupil's edge (a box 8 % too small makes every mm value 8 % too large). The
diameter is --pupil-diameter-mm if given (and recorded in the --session), else the one a
resumed session records (set by this flag or in the desktop tool), else a synthetic video's
own (from its <stem>.json, when that records this video's hash), else 11.71 mm: the mean
human corneal diameter (the scale Cataract-LMM uses), not a pupil's size, so on a pupil box
of a real video give --pupil-diameter-mm (a dilated pupil is about 7-9 mm).

output: frame,time_s,x,y,vx,vy,ax,ay,speed, then the tool and pupil in image pixels
(*_px), pupil_size_px, gap, interpolated, then x_abs,y_abs,vx_abs,vy_abs,ax_abs,ay_abs:
the tool centre in the image, measured from its top-left corner (not from the pupil), in
--units (mm: px x the pupil diameter / the smoothed pupil box size, the scale of x, y;
pupil: px / that size; px: the same as tool_*_px), differentiated as vx, vy. It runs
from the first to the last frame where both targets have a box: frames lost before or
after those are left out (a warning says how many: the trial is then shorter), frames
lost in between are empty cells with gap=1 (with --fill-gaps: boxes drawn linearly between
the good ones around them, interpolated=1; frames where the video shows nothing, a blank
or black frame, are lost). vx, vy, ax, ay are Savitzky-Golay
derivatives (order 2, a 0.3 s window rounded to an odd number of frames: 9 frames = 0.36
s at 25 fps), so they are smoothed: at 25 fps the velocity keeps 88 % of a 1 Hz motion,
24 % of 3 Hz and 1 % of 10 Hz. The JSON sidecar records the video hash, fps, trackers,
all parameters, the window used (meta.provenance.kinematics: samples and seconds) and
every channel's units (meta.channel_units: mm, mm/s, mm/s^2, px, ...).

variable frame rate (a phone's or a screen recorder's video: frames shown at uneven
intervals, as the container's timestamps say): the boxes are interpolated from each frame's
own time onto a regular clock at the video's average rate before the derivatives, so time_s
is the real time; frame is then the frame shown nearest each sample. The summary says so,
and meta.provenance.variable_frame_rate records the frame intervals.
"""

EVAL_EPILOG = f"""\
examples:
  surgpath synth video clip.mp4 --seconds 10 --seed 1      # writes clip.truth.csv too
  surgpath track-eval clip.mp4 clip.truth.csv
  surgpath track-eval clip.mp4 --trackers csrt,kcf --pupil-trackers pupil --json
  # every tracker (those this OpenCV offers):
  surgpath track-eval clip.mp4 --trackers {TOOL_TRACKERS.replace(", ", ",")} \\
      --pupil-trackers {PUPIL_TRACKERS.replace(", ", ",")}

By default a set of the trackers is run, not all of them (those this OpenCV offers):
  tool:  {EVAL_TOOL_DEFAULT}
  pupil: {EVAL_PUPIL_DEFAULT}
--trackers and --pupil-trackers name others (the example above runs all). Each tracker is
run with and without reflection removal (--reflections) on its target, initialised from
the truth's frame-0 boxes. Errors: pupil box centre; tool at the tip point. The mean and
median are over the frames the tracker kept: lost frames are left out of them (a tracker
lost most of the time can show a small mean), so the table shows the lost share beside
them; ">20px" counts lost frames as over 20 px. Rows are ranked as the default is chosen:
runs with at most 5 % of frames over 20 px first, by mean error; then the others by
">20px". The default pair's tool trajectory is compared with the true one: the Pearson
correlation (the smaller of x and y; no scale changes it) and, from a linear fit, the
scale (px per pupil size) and the error left after the fit. A synthetic video's truth is
checked against the video (hash and frame rate in <stem>.json); another video's is refused.
"""


def register(reg: Any) -> None:
    """Add ``track`` and ``track-eval``: track a video, and score trackers against truth.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the commands are added to it.
    """
    p = reg.command(
        "track",
        help="track pupil and tool in a microscope video and write the tool trajectory",
        description=(
            "Track the pupil and the instrument in a video (initial boxes on the command line\n"
            "or from a session file) and write the tool trajectory (CSV + JSON sidecar)."
        ),
        epilog=TRACK_EPILOG,
    )
    p.add_argument("video", type=Path, help="the video file (MP4/H.264, AVI, ...)")
    p.add_argument(
        "--pupil",
        metavar="X,Y,W,H",
        help="pupil box at --frame, in pixels, on the pupil's edge (its size sets the mm scale)",
    )
    p.add_argument("--tool", metavar="X,Y,W,H", help="tool-tip box at --frame, in pixels")
    p.add_argument("--frame", type=int, default=None, help="frame of the given boxes (default 0)")
    p.add_argument(
        "--stop-frame",
        type=int,
        default=None,
        help="track up to this frame, exclusive (default: the end of the video)",
    )
    p.add_argument(
        "--tracker",
        help=f"tracker for the tool: {TOOL_TRACKERS} (those this OpenCV offers; default tip, "
        "the tool-tip locator, the most accurate in track-eval over 5 synthetic videos, "
        "benchmarks/results/tracking.md)",
    )
    p.add_argument(
        "--pupil-tracker",
        help=f"tracker for the pupil: {PUPIL_TRACKERS} (default pupil, the pupil locator, "
        "chosen by the same benchmark)",
    )
    p.add_argument(
        "--reflections",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="remove specular reflections on both targets (or not; default off on both, "
        "chosen by the same benchmark)",
    )
    for t in ("pupil", "tool"):
        p.add_argument(
            f"--{t}-reflections",
            action=argparse.BooleanOptionalAction,
            default=None,
            help=f"reflection removal on the {t} only (overrides --reflections)",
        )
    p.add_argument(
        "--session",
        type=Path,
        help="session JSON: resumed if it exists, else created; saved after every change",
    )
    p.add_argument(
        "--pupil-diameter-mm",
        type=float,
        default=None,
        help="real size of the pupil box for mm output, "
        f"{MIN_PUPIL_DIAMETER_MM:g}-{MAX_PUPIL_DIAMETER_MM:g} mm, recorded in the session "
        "(with --no-track: used for this output only) "
        "(default: the session's, else a synthetic video's own, from its sidecar, else "
        f"{CORNEAL_DIAMETER_MM:g} mm, the mean corneal diameter: see below)",
    )
    p.add_argument("--units", choices=("mm", "pupil", "px"), default="mm", help="output units")
    p.add_argument(
        "--fill-gaps",
        action="store_true",
        help="fill the frames lost between two good boxes linearly, both targets (as the "
        "desktop tool's Edit > Interpolate gaps; recorded in the --session, but with "
        "--no-track in this output only; the CSV marks "
        "them interpolated=1): a path with gaps is refused by suggest and reference "
        "(stream takes it: its lost samples); default off (they stay empty cells, gap=1)",
    )
    p.add_argument(
        "--max-gap-s",
        type=float,
        default=None,
        metavar="SECONDS",
        help="with --fill-gaps: fill only gaps up to this long (default: any length); "
        "longer ones stay gaps",
    )
    p.add_argument(
        "--no-track",
        action="store_true",
        help="track nothing: write the trajectory of the --session (which must exist) as it "
        "is, corrections and all, e.g. after the desktop tool, or with --fill-gaps or other "
        "--units; a long video's tracking is not run again for that. The session file is "
        "left as it is (no --pupil, --tool or --frame: correct boxes by tracking, or in the "
        "desktop tool)",
    )
    p.add_argument(
        "--allow-truncated",
        action="store_true",
        help="track a truncated video (cut short or damaged: fewer frames decode than its "
        "container declares) on the frames that decode, with a warning; without it such a "
        "video is refused",
    )
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        help="trajectory CSV to write (+ <stem>.json; not the video's own files)",
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=_track)

    e = reg.command(
        "track-eval",
        help="score trackers and reflection settings against ground-truth boxes",
        description=(
            "Run trackers x reflection settings (a default set, or those named) on a video\n"
            "with ground truth and report centre errors, IoU, lost frames, speed and the\n"
            "trajectory correlation."
        ),
        epilog=EVAL_EPILOG,
    )
    e.add_argument("video", type=Path, help="the video file")
    e.add_argument(
        "truth", type=Path, nargs="?", help="ground-truth CSV (default <stem>.truth.csv)"
    )
    e.add_argument(
        "--trackers",
        help=f"comma-separated tool trackers to compare, of {TOOL_TRACKERS} (default "
        f"{EVAL_TOOL_DEFAULT})",
    )
    e.add_argument(
        "--pupil-trackers",
        help=f"comma-separated pupil trackers to compare, of {PUPIL_TRACKERS} (default "
        f"{EVAL_PUPIL_DEFAULT})",
    )
    e.add_argument(
        "--reflections",
        choices=("both", "on", "off"),
        default="both",
        help="reflection settings to try (default both)",
    )
    e.add_argument("--max-frames", type=int, help="evaluate only the first N frames")
    e.add_argument(
        "--out",
        type=Path,
        help="also write the full report as JSON here (a .json; an existing file only when "
        "it is an earlier report)",
    )
    e.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    e.set_defaults(func=_track_eval)


# ---------------------------------------------------------------------- track
def _target_configs(args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    changes: dict[str, dict[str, Any]] = {"pupil": {}, "tool": {}}
    if args.tracker:
        changes["tool"]["tracker"] = args.tracker
    if args.pupil_tracker:
        changes["pupil"]["tracker"] = args.pupil_tracker
    for t in ("pupil", "tool"):
        flag = getattr(args, f"{t}_reflections")
        if flag is None:
            flag = args.reflections
        if flag is not None:
            changes[t]["reflections"] = bool(flag)
    return changes


def _track(args: argparse.Namespace) -> int:
    from surgpath.io_utils import check_output_path
    from surgpath.tracking.kinematics import check_export_path, check_pupil_diameter
    from surgpath.tracking.session import TrackingSession, open_video
    from surgpath.tracking.targets import TargetConfig, default_config, validate_box
    from surgpath.tracking.trackers import check_session_start, check_tracker_for_target

    # everything is checked before anything is read at length or written
    check_output_path(args.out)
    check_export_path(args.out, args.video, args.session)
    if args.session is not None:
        check_output_path(args.session)
    if args.pupil_diameter_mm is not None:
        check_pupil_diameter(args.pupil_diameter_mm, "--pupil-diameter-mm")
    if args.max_gap_s is not None:
        if not args.fill_gaps:
            raise SurgpathInputError("--max-gap-s limits --fill-gaps: give both, or neither")
        if not (math.isfinite(args.max_gap_s) and args.max_gap_s > 0):
            raise SurgpathInputError(
                f"--max-gap-s must be a number of seconds > 0, got {args.max_gap_s:g}"
            )
    changes = _target_configs(args)
    if args.no_track:
        _check_no_track(args, changes)
    for t, ch in changes.items():
        if "tracker" in ch:
            ch["tracker"] = check_tracker_for_target(t, ch["tracker"], allow_model_files=False)
    boxes = {}
    for t in ("pupil", "tool"):
        text = getattr(args, t)
        if text is not None:
            boxes[t] = parse_box(text, f"--{t}")
    resume = args.session is not None and args.session.exists()
    if not resume and len(boxes) < 2:
        raise SurgpathInputError(
            "give both --pupil and --tool boxes (or --session with a saved session)"
        )
    if args.allow_truncated:  # for every reader of it: the session's and the tracking's
        from surgpath.tracking.video import allow_truncated_video

        allow_truncated_video(args.video)
    with open_video(args.video) as reader:
        width, height, n = reader.width, reader.height, reader.frame_count
        truncated = (
            f"truncated video: only {n} of the {reader.declared_frame_count} frames its "
            f"container declares can be decoded; tracked on those {n}"
            if reader.truncated
            else None
        )
    frame = 0 if args.frame is None else args.frame
    if not 0 <= frame < n:
        raise SurgpathInputError(f"--frame {frame} is outside the video (0..{n - 1})")
    for t, b in boxes.items():
        validate_box(b, width, height, f"--{t} box")
    # the session is built in memory, checked, and only then saved (a bad tracker, stop
    # frame or box leaves a session file as it was, or none)
    if resume:
        session = TrackingSession.load(args.session, video_path=args.video, autosave=False)
        for t, ch in changes.items():
            if ch:
                session.set_config(t, **ch)
    else:
        configs = {}
        for t in ("pupil", "tool"):
            base = default_config(t)
            configs[t] = TargetConfig(
                tracker=changes[t].get("tracker", base.tracker),
                reflections=changes[t].get("reflections", base.reflections),
            )
        session = TrackingSession(args.video, configs=configs)
    for t, b in boxes.items():
        session.set_box(t, frame, b)
    if args.pupil_diameter_mm is not None:  # recorded in the session: a later resume keeps it
        session.set_pupil_diameter(args.pupil_diameter_mm)
    if args.no_track:  # the session's boxes as they are: nothing to start a tracker on
        start, stop = 0, session.frame_count
    else:
        start = check_session_start(session, args.stop_frame)
        stop = session.frame_count if args.stop_frame is None else args.stop_frame
    if args.session is not None and not args.no_track:  # --no-track leaves the file as it is
        session.save(args.session)  # from now on saved after every change
    result = None
    if start < stop - 1 and not args.no_track:
        with progress_bar("tracking") as bar:
            result = session.track(start, stop_frame=args.stop_frame, progress=bar)
    from surgpath.tracking.kinematics import segments

    lost_spans = {  # where this run lost each target, before any filling: [first, last]
        t: [
            [start + a, start + b - 1]
            for a, b in segments(session.sources(t)[start:stop] == "lost")
        ]
        for t in session.targets
    }
    filled: dict[str, int] = {}
    if args.fill_gaps:  # after tracking: the gaps are between the boxes it made
        filled = session.interpolate_gaps(max_gap_s=args.max_gap_s)
    from surgpath.tracking.kinematics import (
        coverage_warning,
        session_to_trajectory,
        short_segment_warning,
    )
    from surgpath.tracking.render import rendered_pupil_diameter_mm
    from surgpath.trajectory import write_trajectory

    diameter, diameter_from = args.pupil_diameter_mm, "--pupil-diameter-mm"
    if diameter is None and session.pupil_diameter_mm is not None:
        diameter, diameter_from = session.pupil_diameter_mm, "the session"
    if diameter is None:
        diameter = rendered_pupil_diameter_mm(args.video, session.video_sha256)
        diameter_from = "the video's sidecar"
    if diameter is None:
        diameter, diameter_from = CORNEAL_DIAMETER_MM, "default (mean corneal diameter)"
    traj = session_to_trajectory(session, pupil_diameter_mm=diameter, units=args.units)
    out = write_trajectory(traj, args.out)  # as session.export, keeping what was written
    warning = coverage_warning(traj, start, stop) if result is not None else None
    short = short_segment_warning(traj)
    warnings = [w for w in (truncated, warning, short) if w is not None]
    summary = {
        "out": str(out),
        "session": None if args.session is None else str(args.session),
        "video": str(args.video),
        "frames": session.frame_count,
        "samples": traj.n_samples,
        "first_frame": int(traj.frames[0]),
        "last_frame": int(traj.frames[-1]),
        "start_frame": start,
        "stop_frame": stop,
        # frames the tracking pass went through, the start and other manual frames
        # included (frames_by_source counts "tracked" records only)
        "frames_processed": 0 if result is None else result.frames,
        "tracking_fps": None if result is None else round(result.fps, 2),
        "lost_frames": {} if result is None else result.lost,
        "lost_spans": lost_spans if result is not None else {},
        "filled_frames": filled,
        "frames_by_source": session.counts(),
        "trackers": {t: session.config(t).tracker for t in session.targets},
        "reflections": {t: session.config(t).reflections for t in session.targets},
        "units": args.units,
        "pupil_diameter_mm": diameter,
        "pupil_diameter_from": diameter_from,
        # frame intervals and samples where the video's frame rate varies (None: constant)
        "variable_frame_rate": traj.meta["provenance"].get("variable_frame_rate"),
        "warnings": warnings,
    }
    for w in warnings:
        print(f"surgpath: warning: {w}", file=sys.stderr)
    if args.json:
        print_json(summary)
    else:
        lost = ", ".join(
            f"{t} {k}{_spans_text(lost_spans.get(t, []))}"
            for t, k in summary["lost_frames"].items()
        )
        scale = f"; pupil = {diameter:.2f} mm, {diameter_from}" if args.units == "mm" else ""
        speed = (
            "not tracked (--no-track): the session's boxes as they are"
            if args.no_track
            else f"nothing to track after frame {start}"
            if result is None
            else f"lost: {lost or 'none'}; {summary['tracking_fps']} fps"
        )
        vfr = summary["variable_frame_rate"]
        clock = ""
        if vfr is not None:
            low, _, high = vfr["frame_interval_ms"] or (0, 0, 0)
            clock = (
                f"; variable frame rate (frames {low:g}-{high:g} ms apart): the boxes are "
                f"put on a regular {traj.rate:g} Hz clock at the frames' own times"
            )
        fill = ""
        if args.fill_gaps:
            fill = "; filled: " + (", ".join(f"{t} {k}" for t, k in filled.items()) or "none")
        print(  # the summary on stdout, as every command's; progress stays on stderr
            f"wrote {out} ({traj.n_samples} samples: frames {summary['first_frame']}.."
            f"{summary['last_frame']} of the video's {session.frame_count}; {speed}{fill}"
            f"{scale}{clock})"
        )
    return 0


# ---------------------------------------------------------------------- track-eval
def _check_no_track(args: argparse.Namespace, changes: dict[str, dict[str, Any]]) -> None:
    """Refuse ``--no-track`` without a saved session, or with an option only tracking uses
    (it would be left unused without a word)."""
    if args.session is None or not args.session.exists():
        where = "" if args.session is None else f" ({args.session} does not exist)"
        raise SurgpathInputError(
            f"--no-track writes the trajectory of a saved --session{where}: track first, "
            "or leave --no-track out"
        )
    unused = [f"--{t}-tracker" if t == "pupil" else "--tracker" for t, ch in changes.items()
              if "tracker" in ch]  # fmt: skip
    for flag in ("reflections", "pupil_reflections", "tool_reflections"):
        value = getattr(args, flag)
        if value is not None:  # as the user wrote it: --no-tool-reflections, ...
            unused.append(f"--{'' if value else 'no-'}{flag.replace('_', '-')}")
    if args.stop_frame is not None:
        unused.append("--stop-frame")
    # boxes would be set (and the session rewritten) where nothing is tracked from them
    unused += [
        f"--{flag}" for flag in ("pupil", "tool", "frame") if getattr(args, flag) is not None
    ]
    if unused:
        raise SurgpathInputError(
            f"{' and '.join(unused)} only appl{'ies' if len(unused) == 1 else 'y'} to "
            "tracking, which --no-track leaves out"
        )


def _spans_text(spans: list[list[int]], most: int = 3) -> str:
    """`` (frames 80-89, 120)``: where a target was lost, the first ``most`` spans."""
    if not spans:
        return ""
    parts = [f"{a}" if a == b else f"{a}-{b}" for a, b in spans[:most]]
    more = f" and {len(spans) - most} more" if len(spans) > most else ""
    plural = "s" if len(spans) > 1 or spans[0][0] != spans[0][1] else ""
    return f" (frame{plural} {', '.join(parts)}{more})"


def _names(text: str | None) -> list[str] | None:
    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise SurgpathInputError(f"empty tracker list {text!r}")
    return names


def _track_eval(args: argparse.Namespace) -> int:
    from surgpath.io_utils import atomic_write_json, library_versions
    from surgpath.output_files import check_output_file
    from surgpath.tracking.evaluate import DEFAULT_CANDIDATES, earlier_report, evaluate_video
    from surgpath.tracking.render import video_output_paths

    if args.out is not None:  # not an input, nor anything but an earlier report
        beside = video_output_paths(args.video)
        inputs = [
            (args.video, "the video"),
            (beside["truth"] if args.truth is None else args.truth, "the ground truth"),
            (beside["sidecar"], "the video's sidecar"),
            (beside["truth"], "the video's ground truth"),
            (beside["trajectory"], "the video's rendered tip path"),
            (beside["trajectory_sidecar"], "the video's rendered tip path's sidecar"),
        ]
        check_output_file(
            args.out,
            "track-eval report",
            inputs=inputs,
            earlier=earlier_report,
            suffixes=(".json",),
        )
    if args.max_frames is not None and args.max_frames < 2:
        raise SurgpathInputError(f"--max-frames must be at least 2, got {args.max_frames}")
    candidates = None
    tool, pupil = _names(args.trackers), _names(args.pupil_trackers)
    if tool or pupil:
        candidates = {
            "pupil": pupil or list(DEFAULT_CANDIDATES["pupil"]),
            "tool": tool or list(DEFAULT_CANDIDATES["tool"]),
        }
    refl = {"both": (False, True), "on": (True,), "off": (False,)}[args.reflections]
    with progress_bar("track-eval") as bar:
        report = evaluate_video(
            args.video, args.truth, candidates, refl, max_frames=args.max_frames, progress=bar
        )
    report["versions"] = library_versions()
    if args.out is not None:
        atomic_write_json(args.out, report)
    if args.json:
        print_json(report)
        return 0
    from surgpath.tracking.evaluate import run_key

    print(f"{report['video']}: {report['frames']} frames (truth {report['truth_check']})")
    print("mean, median: over the frames the tracker kept (lost frames left out: read them")
    print("with lost%); >20px counts lost frames as over; rows ranked as the default is chosen")
    head = (
        f"{'target':7s}{'tracker':11s}{'refl':5s}{'lost%':>6s}{'mean px':>8s}{'median':>8s}"
        f"{'>20px':>7s}{'IoU':>6s}{'lost':>6s}{'fps':>8s}"
    )
    print(head)
    targets = list(dict.fromkeys(r["target"] for r in report["runs"]))
    for target in targets:
        rows = sorted((r for r in report["runs"] if r["target"] == target), key=run_key)
        for r in rows:
            share = 100 * r["lost_frames"] / r["frames"] if r["frames"] else float("nan")
            print(
                f"{r['target']:7s}{r['tracker']:11s}{('on' if r['reflections'] else 'off'):5s}"
                f"{share:5.1f}%{r['mean_error_px']:8.2f}{r['median_error_px']:8.2f}"
                f"{100 * r['share_over_20px']:6.1f}%{r['iou']:6.2f}{r['lost_frames']:6d}"
                f"{r['fps']:8.1f}"
            )
    d = report["default"]
    line = (
        f"default: tool {d.get('tracker')} (reflections {d.get('reflections')}), "
        f"pupil {d.get('pupil_tracker')} (reflections {d.get('pupil_reflections')})"
    )
    traj = report.get("trajectory")
    if traj is not None and traj["frames"] < 3:  # trajectory_correlation gives NaN then
        hint = ": raise --max-frames" if args.max_frames is not None else ""
        line += (
            f"; trajectory correlation not computed: too few frames ({traj['frames']} where "
            f"both targets were tracked; it takes at least 3{hint})"
        )
    elif traj is not None:
        line += (
            f"; trajectory correlation r = {traj['correlation']:.4f} (smaller of x, y; no "
            f"scale changes r); linear fit: {traj['scale_px_per_unit']:.1f} px per pupil "
            f"size, {traj['rmse_px']:.2f} px RMSE after it"
        )
    print(line)
    return 0
