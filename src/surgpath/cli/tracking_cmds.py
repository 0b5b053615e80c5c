"""``surgpath track`` and ``surgpath track-eval``: thin layers over :mod:`surgpath.tracking`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from surgpath.cli.common import parse_box, print_json, progress_bar
from surgpath.errors import SurgpathInputError
from surgpath.tracking.kinematics import CORNEAL_DIAMETER_MM

TRACK_EPILOG = """\
examples:
  # initial boxes on frame 0 (x,y,w,h in pixels), default trackers, trajectory in mm
  surgpath track clip.mp4 --pupil 250,180,234,234 --tool 350,261,40,40 --out clip.csv

  # keep a session file (autosaved after every change; resumes, keeps corrections)
  surgpath track clip.mp4 --pupil 250,180,234,234 --tool 350,261,40,40 \\
      --session clip.session.json --out clip.csv
  surgpath track clip.mp4 --session clip.session.json --out clip.csv   # re-run from it

  # another tracker for the tool, no reflection removal on it, a 7.5 mm pupil
  surgpath track clip.mp4 --pupil ... --tool ... --tracker kcf --no-tool-reflections \\
      --pupil-diameter-mm 7.5 --out clip.csv

The CSV has frame,time_s,x,y,vx,vy,ax,ay,... (tool relative to the pupil centre, scaled by
the pupil box size); frames where a target was lost are empty cells with gap=1. The JSON
sidecar beside it records the video hash, fps, trackers and all parameters.
"""

EVAL_EPILOG = """\
examples:
  surgpath synth video clip.mp4 --seconds 10 --seed 1      # writes clip.truth.csv too
  surgpath track-eval clip.mp4 clip.truth.csv
  surgpath track-eval clip.mp4 --trackers csrt,kcf --pupil-trackers pupil --json

Every tracker is run with and without reflection removal on each target, initialised from
the truth's frame-0 boxes. Errors: pupil box centre; tool at the tip point. Lost frames
count as over 20 px. The best run per target is reported as the default, and the tool
trajectory from the two defaults is correlated with the true one after a scale fit.
"""


def register(reg: Any) -> None:
    """Add ``track`` and ``track-eval``."""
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
    p.add_argument("--pupil", metavar="X,Y,W,H", help="pupil box at --frame, in pixels")
    p.add_argument("--tool", metavar="X,Y,W,H", help="tool-tip box at --frame, in pixels")
    p.add_argument("--frame", type=int, default=0, help="frame of the given boxes (default 0)")
    p.add_argument(
        "--stop-frame",
        type=int,
        default=None,
        help="track up to this frame, exclusive (default: the end of the video)",
    )
    p.add_argument("--tracker", help="tracker for the tool (default: the track-eval choice)")
    p.add_argument("--pupil-tracker", help="tracker for the pupil (default: pupil locator)")
    p.add_argument(
        "--reflections",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="remove specular reflections on both targets (or not)",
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
        help="real size of the pupil box for mm output (default: a synthetic video's own, "
        f"from its sidecar, else {CORNEAL_DIAMETER_MM:g} mm, the mean corneal diameter)",
    )
    p.add_argument("--units", choices=("mm", "pupil", "px"), default="mm", help="output units")
    p.add_argument("--out", type=Path, required=True, help="trajectory CSV to write")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=_track)

    e = reg.command(
        "track-eval",
        help="score trackers and reflection settings against ground-truth boxes",
        description=(
            "Run every tracker x reflection setting on a video with ground truth and report\n"
            "centre errors, IoU, lost frames, speed and the trajectory correlation."
        ),
        epilog=EVAL_EPILOG,
    )
    e.add_argument("video", type=Path, help="the video file")
    e.add_argument(
        "truth", type=Path, nargs="?", help="ground-truth CSV (default <stem>.truth.csv)"
    )
    e.add_argument("--trackers", help="comma-separated tool trackers to compare")
    e.add_argument("--pupil-trackers", help="comma-separated pupil trackers to compare")
    e.add_argument(
        "--reflections",
        choices=("both", "on", "off"),
        default="both",
        help="reflection settings to try (default both)",
    )
    e.add_argument("--max-frames", type=int, help="evaluate only the first N frames")
    e.add_argument("--out", type=Path, help="also write the full report as JSON here")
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
    from surgpath.tracking.session import (
        TargetConfig,
        TrackingSession,
        default_config,
        open_video,
        validate_box,
    )

    if args.out.suffix.lower() != ".csv":
        raise SurgpathInputError("--out must be a .csv file", path=args.out)
    from surgpath.io_utils import check_output_path

    check_output_path(args.out)
    if args.pupil_diameter_mm is not None and not args.pupil_diameter_mm > 0:
        raise SurgpathInputError(f"--pupil-diameter-mm must be > 0, got {args.pupil_diameter_mm}")
    changes = _target_configs(args)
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
    # validate everything before anything is written (a bad box leaves no session file)
    with open_video(args.video) as reader:
        width, height, n = reader.width, reader.height, reader.frame_count
    if not 0 <= args.frame < n:
        raise SurgpathInputError(f"--frame {args.frame} is outside the video (0..{n - 1})")
    for t, b in boxes.items():
        validate_box(b, width, height, f"--{t} box")
    configs = {}
    for t in ("pupil", "tool"):
        base = default_config(t)
        configs[t] = TargetConfig(
            tracker=changes[t].get("tracker", base.tracker),
            reflections=changes[t].get("reflections", base.reflections),
        )
    if resume:
        session = TrackingSession.load(args.session, video_path=args.video)
        for t, ch in changes.items():
            if ch:
                session.set_config(t, **ch)
    else:
        session = TrackingSession(args.video, configs=configs, autosave=args.session)
    for t, b in boxes.items():
        session.set_box(t, args.frame, b)
    starts = [session.manual_frames(t)[0] for t in ("pupil", "tool") if session.manual_frames(t)]
    if len(starts) < 2:
        raise SurgpathInputError("the session has no manual box for both pupil and tool")
    start = min(starts)
    result = None
    if start < session.frame_count - 1:
        with progress_bar("tracking") as bar:
            result = session.track(start, stop_frame=args.stop_frame, progress=bar)
    from surgpath.tracking.kinematics import session_to_trajectory
    from surgpath.tracking.render import rendered_pupil_diameter_mm
    from surgpath.trajectory import write_trajectory

    diameter, diameter_from = args.pupil_diameter_mm, "--pupil-diameter-mm"
    if diameter is None:
        diameter, diameter_from = rendered_pupil_diameter_mm(args.video), "the video's sidecar"
    if diameter is None:
        diameter, diameter_from = CORNEAL_DIAMETER_MM, "default (mean corneal diameter)"
    traj = session_to_trajectory(session, pupil_diameter_mm=diameter, units=args.units)
    out = write_trajectory(traj, args.out)  # as session.export, keeping what was written
    summary = {
        "out": str(out),
        "session": None if args.session is None else str(args.session),
        "video": str(args.video),
        "frames": session.frame_count,
        "samples": traj.n_samples,
        "first_frame": int(traj.frames[0]),
        "last_frame": int(traj.frames[-1]),
        "tracked_frames": 0 if result is None else result.frames,
        "tracking_fps": None if result is None else round(result.fps, 2),
        "lost_frames": {} if result is None else result.lost,
        "frames_by_source": session.counts(),
        "trackers": {t: session.config(t).tracker for t in session.targets},
        "reflections": {t: session.config(t).reflections for t in session.targets},
        "units": args.units,
        "pupil_diameter_mm": diameter,
        "pupil_diameter_from": diameter_from,
    }
    if args.json:
        print_json(summary)
    else:
        lost = ", ".join(f"{t} {k}" for t, k in summary["lost_frames"].items())
        scale = f"; pupil = {diameter:.2f} mm, {diameter_from}" if args.units == "mm" else ""
        print(  # the summary on stdout, as every command's; progress stays on stderr
            f"wrote {out} ({traj.n_samples} samples: frames {summary['first_frame']}.."
            f"{summary['last_frame']} of the video's {session.frame_count}; "
            f"lost: {lost or 'none'}; "
            f"{summary['tracking_fps']} fps{scale})"
        )
    return 0


# ---------------------------------------------------------------------- track-eval
def _names(text: str | None) -> list[str] | None:
    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise SurgpathInputError(f"empty tracker list {text!r}")
    return names


def _track_eval(args: argparse.Namespace) -> int:
    from surgpath.io_utils import atomic_write_json, check_output_path, library_versions
    from surgpath.tracking.evaluate import DEFAULT_CANDIDATES, evaluate_video

    if args.out is not None:
        check_output_path(args.out)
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
    print(f"{report['video']}: {report['frames']} frames")
    head = (
        f"{'target':7s}{'tracker':11s}{'refl':5s}{'mean px':>8s}{'median':>8s}{'>20px':>7s}"
        f"{'IoU':>6s}{'lost':>6s}{'fps':>8s}"
    )
    print(head)
    for r in report["runs"]:
        print(
            f"{r['target']:7s}{r['tracker']:11s}{('on' if r['reflections'] else 'off'):5s}"
            f"{r['mean_error_px']:8.2f}{r['median_error_px']:8.2f}"
            f"{100 * r['share_over_20px']:6.1f}%{r['iou']:6.2f}{r['lost_frames']:6d}"
            f"{r['fps']:8.1f}"
        )
    d = report["default"]
    print(
        f"default: tool {d.get('tracker')} (reflections {d.get('reflections')}), "
        f"pupil {d.get('pupil_tracker')} (reflections {d.get('pupil_reflections')}); "
        f"trajectory correlation {report['trajectory_correlation']:.4f}"
    )
    return 0
