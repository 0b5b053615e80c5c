"""``surgpath synth video``: a synthetic microscope video with ground-truth boxes."""

from __future__ import annotations

import argparse
import sys

from surgpath.cli import Registry
from surgpath.cli.common import print_json, progress_bar

EPILOG = """\
examples:
  surgpath synth video clip.mp4
      10 s, 25 fps, seed 0: clip.mp4 + clip.truth.csv + clip.trajectory.csv + clip.json
  surgpath synth video novice.mp4 --seconds 20 --skill 0.1 --seed 3
  surgpath synth video expert.mp4 --skill 0.9 --fps 30 --json

what is in it:
  720x576 H.264 (yuv420p): iris, pupil with the red fundus reflex, limbus, sclera; a
  cystotome entering through the corneal incision whose tip follows a synthetic
  capsulorhexis (surgpath.data.synthetic.generate_trial(skill, seed, rate=fps));
  moving corneal reflections, microscope zoom/pan drift, eye motion, noise, motion blur.

ground truth (<stem>.truth.csv, one row per frame, pixels):
  frame,pupil_x,pupil_y,pupil_w,pupil_h,tool_x,tool_y,tool_w,tool_h,tip_x,tip_y
  pupil box = bounding box of the pupil circle (top-left + size); tool box = 40x40 square
  centred on the true tip point; tip_x,tip_y = the instrument's sharp end.
  Evaluate a tracker on it with: surgpath track-eval clip.mp4 clip.truth.csv
  Track it with: surgpath track clip.mp4 --pupil ... --tool ... --out clip.tool.csv
  (clip.json holds the true pupil size that track scales by: an --out of clip.csv, whose
  sidecar would be clip.json, is refused)

outputs: an earlier render of OUT is replaced; any other existing file among the five
(e.g. clip.json being another trajectory's sidecar) is refused unless --overwrite. The
five files are written to a temporary folder first and renamed into place together: a
failed or interrupted render leaves all the old files or all the new ones.
"""


def register(reg: Registry) -> None:
    """Add ``synth video``: render a synthetic microscope video with ground-truth boxes.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the command is added to it.
    """
    p = reg.group_command(
        "synth",
        "video",
        help="render a synthetic capsulorhexis microscope video with ground-truth boxes",
        description=(
            "Render a synthetic 720x576 H.264 microscope video of a capsulorhexis, with\n"
            "per-frame ground-truth pupil and tool boxes, the tip path (mm) and a JSON\n"
            "sidecar with the seed and all parameters."
        ),
        epilog=EPILOG,
    )
    p.add_argument("out", metavar="OUT.mp4", help="the video to write (.mp4, .mov or .mkv)")
    p.add_argument("--seconds", type=float, default=10.0, help="length in seconds (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the trial and scene (default 0)")
    p.add_argument("--fps", type=float, default=25.0, help="frame rate (default 25)")
    p.add_argument(
        "--skill",
        type=float,
        default=0.5,
        help="surgeon skill of the synthetic trial, 0 novice .. 1 expert (default 0.5)",
    )
    p.add_argument("--crf", type=int, default=None, help="x264 quality (default 23; lower=better)")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace existing files at the output names that are not an earlier render of "
        "OUT (an earlier render of OUT is always replaced)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from surgpath.data.synthetic import check_seed
    from surgpath.io_utils import check_output_path
    from surgpath.tracking.render import SceneParams, check_video_outputs, render_video

    check_seed(args.seed, "--seed")
    check_output_path(args.out)
    check_video_outputs(args.out, overwrite=args.overwrite)
    params = SceneParams()
    if args.crf is not None:
        from surgpath.errors import SurgpathInputError

        if not 0 <= args.crf <= 51:
            raise SurgpathInputError(f"--crf must be 0..51, got {args.crf}")
        params = replace(params, crf=args.crf)
    with progress_bar("rendering video") as bar:
        res = render_video(
            args.out,
            seconds=args.seconds,
            seed=args.seed,
            fps=args.fps,
            skill=args.skill,
            params=params,
            progress=bar,
            overwrite=args.overwrite,
        )
    summary = {
        "video": str(res.video_path),
        "truth": str(res.truth_path),
        "trajectory": str(res.trajectory_path),
        "sidecar": str(res.sidecar_path),
        "frames": res.n_frames,
        "fps": res.fps,
        "width": params.width,
        "height": params.height,
        "seed": args.seed,
        "skill": args.skill,
        "label": res.trajectory.meta.get("label"),
        "render_seconds": round(res.seconds_elapsed, 3),
        "render_fps": round(res.n_frames / max(res.seconds_elapsed, 1e-9), 1),
    }
    if args.json:
        print_json(summary)
    else:
        print(
            f"wrote {res.video_path} ({res.n_frames} frames, {params.width}x{params.height}, "
            f"{res.fps:g} fps, {summary['render_fps']} frames/s)",
            file=sys.stdout,
        )
        print(f"  ground truth: {res.truth_path}")
        print(f"  tip path (mm): {res.trajectory_path}")
        print(f"  parameters: {res.sidecar_path}")
    return 0
