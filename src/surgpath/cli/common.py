"""Helpers shared by the command modules: JSON output, progress bars, argument parsing."""

from __future__ import annotations

import contextlib
import json
import re
import sys
from collections.abc import Callable, Iterator, Mapping
from typing import Any

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import json_default
from surgpath.progress import ProgressCallback

EXPERT_HELP = "expert trajectory CSV (repeat for several: one reference from all)"


def add_teacher_arguments(parser: Any, saved: bool = True) -> None:
    """Add ``--expert E.csv`` (repeatable) and, with ``saved``, ``--reference REF_DIR``.

    One of them is required; ``suggest`` and ``stream`` take either, ``reference`` builds
    the folder from experts.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser; the arguments are added to it.
    saved : bool
        Offer ``--reference`` as a mutually exclusive alternative to ``--expert``; when
        False, ``--expert`` alone is added, and required.
    """
    if not saved:
        parser.add_argument(
            "--expert", required=True, action="append", metavar="E.csv", help=EXPERT_HELP
        )
        return
    teacher = parser.add_mutually_exclusive_group(required=True)
    teacher.add_argument("--expert", action="append", metavar="E.csv", help=EXPERT_HELP)
    teacher.add_argument(
        "--reference",
        metavar="REF_DIR",
        help="a saved expert reference (surgpath reference), instead of --expert",
    )


def add_fill_gaps_option(parser: Any) -> None:
    """``--fill-gaps-s S``: the longest gap in a loaded trial filled before use.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    """
    from surgpath.data.gaps import DEFAULT_FILL_GAPS_S

    parser.add_argument(
        "--fill-gaps-s",
        type=float,
        default=DEFAULT_FILL_GAPS_S,
        metavar="S",
        help="fill gaps in the trials (rows without a position: a Cataract-LMM frame where "
        "the tool is not visible, a tracker's lost frame) of up to S seconds on a straight "
        "line, and cut those before the first and after the last position; a longer gap is "
        f"refused, naming it (default {DEFAULT_FILL_GAPS_S:g}; 0 fills none)",
    )


def gap_load_options(args: Any) -> dict[str, Any]:
    """Loader options that let ``--fill-gaps-s`` see a CSV data set's gaps.

    A CSV's empty cells are refused as it is read unless the loader allows them; with
    ``--fill-gaps-s S`` (S > 0) they are read as gaps, for :func:`fill_loaded_gaps` to fill
    or to refuse by their length. The other formats read their gaps anyway.

    Parameters
    ----------
    args : argparse.Namespace
        With ``data``, ``format`` and ``fill_gaps_s``.

    Returns
    -------
    dict
        ``{"allow_nan": True}`` for a CSV data set when gaps are filled, else ``{}``.
    """
    from surgpath.data import detect_format

    if not args.fill_gaps_s or args.fill_gaps_s <= 0:
        return {}
    fmt = args.format or detect_format(args.data)
    return {"allow_nan": True} if fmt == "csv" else {}


def fill_loaded_gaps(trajs: Any, args: Any) -> Any:
    """The loaded trials with their short gaps filled (``--fill-gaps-s``); a note on stderr.

    Parameters
    ----------
    trajs : list of Trajectory
        As loaded.
    args : argparse.Namespace
        With ``fill_gaps_s``.

    Returns
    -------
    list of Trajectory
        See :func:`surgpath.data.gaps.fill_dataset_gaps`.
    """
    from surgpath.data.gaps import fill_dataset_gaps

    out, note = fill_dataset_gaps(trajs, args.fill_gaps_s)
    if note:
        sys.stderr.write(note + "\n")
    return out


def command_line(args: Any) -> str | None:
    """The command as the user typed it (``surgpath`` and its arguments), for a record.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed by :func:`surgpath.cli.main`, which keeps the raw arguments in ``argv``.

    Returns
    -------
    str or None
        Shell-quoted; None when the arguments were not kept.

    Examples
    --------
    >>> import argparse
    >>> command_line(argparse.Namespace(argv=["demo", "--out", "my demo"]))
    "surgpath demo --out 'my demo'"
    """
    import shlex

    argv = getattr(args, "argv", None)
    return None if argv is None else "surgpath " + shlex.join(argv)


def print_json(obj: Any) -> None:
    """Print one JSON object on stdout (and nothing else there), strict: NaN is null.

    Parameters
    ----------
    obj : Any
        Anything :func:`json.dumps` takes with :func:`surgpath.io_utils.json_default`
        (numpy arrays and scalars, paths). NaN and infinities are written as ``null``.
    """
    from surgpath.io_utils import json_finite

    text = json.dumps(obj, indent=2, default=json_default)
    if "NaN" in text or "Infinity" in text:  # numpy scalars come through json_default
        text = json.dumps(json_finite(json.loads(text)), indent=2, allow_nan=False)
    sys.stdout.write(text + "\n")


def parse_box(text: str, what: str = "box") -> tuple[float, float, float, float]:
    """Parse ``X,Y,W,H`` into four floats, with a one-line error on bad input.

    Parameters
    ----------
    text : str
        Four comma-separated numbers, as typed on the command line.
    what : str
        What the box is (e.g. the option's name), for the error message.

    Returns
    -------
    tuple of float
        ``(x, y, w, h)``.

    Raises
    ------
    SurgpathInputError
        When a part is not a number or there are not exactly four parts.
    """
    parts = text.split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise SurgpathInputError(f"{what} must be X,Y,W,H numbers, got {text!r}") from None
    if len(vals) != 4:
        raise SurgpathInputError(f"{what} must be X,Y,W,H (4 numbers), got {text!r}")
    return vals  # type: ignore[return-value]


@contextlib.contextmanager
def progress_bar(description: str = "working") -> Iterator[ProgressCallback]:
    """Show a rich progress bar on stderr, driven by a library progress callback.

    Parameters
    ----------
    description : str
        The bar's label; a callback's ``message`` is appended to it after a colon.

    Yields
    ------
    callable
        ``callback(done, total, message)``; pass it as ``progress=`` to library functions.
        The bar is hidden when stderr is not a terminal (scripts, CI, ``--json`` pipes).
    """
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TaskProgressColumn, TimeRemainingColumn

    console = Console(stderr=True)
    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        TaskProgressColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    ) as bar:
        task = bar.add_task(description, total=None)

        def callback(done: int, total: int, message: str = "") -> None:
            desc = f"{description}: {message}" if message else description
            bar.update(task, completed=done, total=total, description=desc)

        yield callback


@contextlib.contextmanager
def stage_bars() -> Iterator[Callable[[str], ProgressCallback]]:
    """Show progress bars for a multi-stage run, one bar per stage, on stderr.

    The bars stay on the terminal when the run ends and are hidden when stderr is not a
    terminal.

    Yields
    ------
    callable
        ``stage(name)``: adds a bar labelled ``name`` and returns its progress callback
        ``callback(done, total, message)`` (the message is not shown).
    """
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TaskProgressColumn, TimeElapsedColumn

    console = Console(stderr=True)
    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        TaskProgressColumn(),
        TimeElapsedColumn(),
        console=console,
        disable=not console.is_terminal,
    ) as bar:

        def stage(name: str) -> ProgressCallback:
            task = bar.add_task(name, total=None)

            def callback(done: int, total: int, message: str = "") -> None:
                bar.update(task, completed=done, total=total)

            return callback

        yield stage


def experiment_lines(summary: dict[str, Any], scale: str = "the length scale") -> list[str]:
    """Format one line per experiment of a ``run_experiments`` summary, for the terminal.

    Guide, the primary judge with its two controls, every other judge (with its low-pass
    control), tremor and back-and-forth changes and the mean deviation; with several
    construction seeds, the judge's range over them too.

    Parameters
    ----------
    summary : dict
        The summary; its entries that are dicts with a ``judge_improvement_pct`` are the
        experiments, in run order, and its ``judges`` entry names the judges.
    scale : str
        What the mean deviation is a percentage of (the length scale's name).

    Returns
    -------
    list of str
        One indented line per experiment; empty when the summary has none.
    """
    nan = float("nan")
    others = [n for n in summary.get("judges", {}) if n != "judge"]
    lines = []
    for key, row in summary.items():  # experiments in run order: (a) by b/a, (b), (c), (e)
        if not (isinstance(row, dict) and "judge_improvement_pct" in row):
            continue
        cells = [
            f"{key:<15} guide {row['guide_improvement_pct']:+6.1f} %",
            f"judge {row['judge_improvement_pct']:+6.1f} % "
            f"(control {row['control_judge_improvement_pct']:+5.1f}, "
            f"low-pass {row.get('lowpass_judge_improvement_pct', nan):+5.1f})",
        ]
        for name in others:
            gain = row.get(f"{name}_improvement_pct", nan)
            low = row.get(f"{name}_lowpass_improvement_pct", nan)
            cells.append(f"{name} {gain:+6.1f} % (low-pass {low:+6.1f})")
        tremor = 0.0 - row["tremor_reduction_pct"]  # a change, not a reduction (no -0)
        reversals = 0.0 - row.get("back_and_forth_reduction_pct", nan)
        cells.append(f"tremor {tremor:+.0f} %")
        cells.append(f"back-and-forth {reversals:+.0f} %")
        cells.append(f"deviation {100 * row['deviation_mean_fraction']:.2f} % of {scale}")
        n_seeds = row.get("judge_seed_n", 1)
        if isinstance(n_seeds, int | float) and n_seeds > 1:
            cells.append(
                f"judge over {int(n_seeds)} construction seeds {row['judge_seed_min_pct']:+.1f} "
                f"to {row['judge_seed_max_pct']:+.1f} %"
            )
        lines.append("  " + "  ".join(cells))
    return lines


def note_slow_experts(experts: Any, model_rate: float | None) -> None:
    """A note on stderr for each expert path below the guide's rate (resampled up to it).

    Parameters
    ----------
    experts : sequence of Trajectory
        The expert paths as read.
    model_rate : float or None
        The guide's rate in Hz (None: a model that records none, nothing to say).
    """
    from surgpath.skill.assess import upsampled_band_note

    for e in experts if model_rate else ():
        note = upsampled_band_note(
            f"the expert {e.trial_id or e.meta.get('path', '')}".rstrip(),
            e.rate,
            float(model_rate),
            "which the guide reads: the expert statistics there are the resampling's, "
            "not an expert's (record the expert at the guide's rate, or train a guide at "
            "the expert's)",
        )
        if note:
            sys.stderr.write(f"note: {note}\n")


#: The construction's field names (as its errors name them) and the options that set them.
CONSTRUCTION_OPTIONS = {
    "ratio b/a": "--ratio",
    "steps": "--steps",
    "lr": "--lr",
    "seed": "--seed",
    "deviation_budget": "--budget",
    "evenness_weight": "--evenness-weight",
    "backtrack_weight": "--backtrack-weight",
    "length_budget": "--length-budget",
    "economy_weight": "--economy-weight",
    "reversal_weight": "--reversal-weight",
    "reversal_to_expert": "--reversal-to-expert",
    "online span": "--span",
    "online hop": "--hop",
}


def said_with_options(err: SurgpathInputError, names: Mapping[str, str]) -> SurgpathInputError:
    """``err`` with the library's field names replaced by the command's options.

    Parameters
    ----------
    err : SurgpathInputError
        Raised by a library configuration (e.g. ``ConstructionConfig``).
    names : mapping of str to str
        Field name (as the message writes it) to option (``{"steps": "--steps"}``).

    Returns
    -------
    SurgpathInputError
        The same error (path and line kept) in the options' words.

    Examples
    --------
    >>> e = SurgpathInputError("evenness_weight must be a finite number >= 0, got -1")
    >>> said_with_options(e, CONSTRUCTION_OPTIONS).message
    '--evenness-weight must be a finite number >= 0, got -1'
    """
    text = err.message
    for name in sorted(names, key=len, reverse=True):
        text = re.sub(rf"(?<![\w-]){re.escape(name)}(?![\w-])", names[name], text)
    return SurgpathInputError(text, path=err.path, line=err.line)
