"""``surgpath gui``: the desktop tool, and its offscreen screenshot mode."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from surgpath.cli.common import print_json
from surgpath.errors import SurgpathInputError

if TYPE_CHECKING:
    from surgpath.cli import Registry

EPILOG = """\
examples:
  surgpath gui                                   # open the window, choose a video there
  surgpath gui case01.mp4                        # open a video (and its autosaved session)
  surgpath gui case01.mp4 --session s.json       # open a saved tracking session
  surgpath gui case01.mp4 --model model/ --suggested p.csv   # skill view + suggested path
  surgpath gui case01.mp4 --screenshot shot.png --frame 120  # render offscreen and exit

In the window: draw the pupil box (P) and the tool box (T) with the mouse, track forward
(Ctrl+T), pause and go back to redraw a box, re-track from there; export the trajectory CSV
(Ctrl+E). Help > Keyboard shortcuts lists every key.
"""


def register(reg: Registry) -> None:
    """Add ``surgpath gui``: open the desktop tool, or render it offscreen to a PNG.

    Parameters
    ----------
    reg : Registry
        The CLI's :class:`~surgpath.cli.Registry`; the command is added to it.
    """
    p = reg.command(
        "gui",
        help="the desktop tool: video, boxes, tracking, corrections, plots, skill view",
        description=(
            "Open the surgpath desktop tool. With --screenshot, render the window offscreen to "
            "a PNG and exit (for docs and tests)."
        ),
        epilog=EPILOG,
    )
    p.add_argument("video", nargs="?", help="video to open (H.264 MP4, AVI, ...)")
    p.add_argument(
        "--session",
        metavar="S",
        help="tracking session file to open (default: the one last used for the video, else "
        "the one autosaved beside it, <stem>.session.json; a screenshot shows the latter and "
        "writes nothing)",
    )
    p.add_argument("--model", metavar="DIR", help="skill model folder (from `surgpath train`)")
    p.add_argument("--suggested", metavar="P.csv", help="suggested path from `surgpath suggest`")
    p.add_argument(
        "--screenshot",
        metavar="OUT.png",
        help="render offscreen to this PNG and exit (an existing file is replaced only when "
        "it is an earlier screenshot)",
    )
    p.add_argument("--frame", type=int, metavar="K", help="frame to show in the screenshot")
    p.add_argument("--json", action="store_true", help="with --screenshot: print a JSON summary")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    if args.video is not None and not Path(args.video).is_file():
        raise SurgpathInputError("no such video file", path=args.video)
    if args.screenshot is None:
        for flag, given in (("--frame", args.frame is not None), ("--json", args.json)):
            if given:  # the window would open and wait for the user, the flag unused
                raise SurgpathInputError(f"{flag} goes with --screenshot")
        from surgpath.gui.app import run_gui

        return run_gui(args.video, args.session, args.model, args.suggested)
    if args.video is None:
        raise SurgpathInputError("--screenshot needs a VIDEO")
    from surgpath.gui.screenshot import render_screenshot

    out = render_screenshot(
        args.video,
        args.screenshot,
        frame=args.frame,
        session=args.session,
        model=args.model,
        suggested=args.suggested,
    )
    if args.json:
        print_json({"screenshot": str(out), "video": str(args.video), "frame": args.frame})
    return 0
