"""``surgpath demo``: the whole chain on the embedded synthetic data."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from surgpath.cli.common import experiment_lines, print_json, stage_bars

if TYPE_CHECKING:
    from surgpath.cli import Registry

EPILOG = """examples:
  surgpath demo --quick                 # about 2.5 minutes on 2 cores
  surgpath demo --out surgpath-demo     # the full run (generate, train guide and judge,
                                        # construct, evaluate, track a video, report.html)
"""


def _run(args: argparse.Namespace) -> int:
    from surgpath.data.synthetic import check_seed
    from surgpath.demo import DemoConfig, check_demo_folder, run_demo
    from surgpath.workers import check_workers, default_workers

    check_seed(args.seed, "--seed")
    workers = default_workers() if args.workers is None else check_workers(args.workers)
    check_demo_folder(args.out)  # before any work: never over a folder of other files

    cfg = DemoConfig.quick(seed=args.seed) if args.quick else DemoConfig(seed=args.seed)
    with stage_bars() as stage:
        res = run_demo(args.out, cfg, stage=stage, workers=workers)
    summary = {
        "out_dir": str(res.out_dir),
        "report": str(res.report),
        "seconds": round(res.seconds, 1),
        "summary": res.summary,
    }
    if args.json:
        print_json(summary)
        return 0
    s = res.summary
    print(f"surgpath demo finished in {res.seconds:.0f} s", file=sys.stderr)
    print(
        "  (judge = FCN on positions, judge_velocity = FCN on velocities; both independent; "
        "control = same-size random change, low-pass = the novice filtered to the same tremor; "
        "reductions are negative)",
        file=sys.stderr,
    )
    for line in experiment_lines(s, scale="the pupil"):
        print(line)
    print(f"report: {res.report}")
    _next_steps(res)
    return 0


def _next_steps(res) -> None:
    """Commands to try on the demo's own outputs (stderr: stdout stays the results)."""
    o = res.out_dir
    lines = []
    if res.novice_path and res.expert_path:
        n, e = res.novice_path, res.expert_path
        lines += [
            f"surgpath assess {o}/guide {n}",
            f"surgpath suggest {o}/guide --novice {n} --expert {e} --judge {o}/judge "
            f"--out {o}/suggested.csv --report {o}/suggested.html",
        ]
    if res.video and res.video_boxes and res.expert_path:
        # the chain from the video: its frame-0 boxes (a user draws them in the GUI), the
        # tracked path at the video's 25 fps, a suggestion by the 30 Hz guide
        tool = res.video.with_name("eye.tool.csv")
        pupil_box, tool_box = res.video_boxes
        lines.append(
            f"surgpath track {res.video} --pupil {pupil_box} --tool {tool_box} --out {tool}"
        )
        if res.video_suggestable:
            lines.append(
                f"surgpath suggest {o}/guide --novice {tool} --expert {res.expert_path} "
                f"--judge {o}/judge --out {tool.with_name('eye.suggested.csv')}"
            )
    if res.video:
        lines.append(f"surgpath gui {res.video}")
    if lines:
        print("next, on these outputs:", file=sys.stderr)
        for line in lines:
            print(f"  {line}", file=sys.stderr)


def register(reg: Registry) -> None:
    """Add ``surgpath demo``: the whole chain on synthetic data, ending in ``report.html``.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the command is added to it.
    """
    p = reg.command(
        "demo",
        help="run the whole chain on synthetic data and write report.html",
        description=(
            "Generate synthetic capsulorhexis trials, train the guide (CNN-FFT) and an\n"
            "independent judge (FCN), construct suggested paths (the paper's experiments),\n"
            "render and track a microscope video, and write a self-contained report.html."
        ),
        epilog=EPILOG,
    )
    p.add_argument("--out", default="surgpath-demo", help="output folder (default: %(default)s)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="a faster run (~2.5 minutes): fewer epochs, steps and controls",
    )
    p.add_argument("--seed", type=int, default=0, help="master seed (default: %(default)s)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help=(
            "processes that train the guide and the two judges side by side, then construct "
            "the suggested paths (default: 2 on a machine with two cores or more, else 1); "
            "the models and every figure are the same with any N"
        ),
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_run)
