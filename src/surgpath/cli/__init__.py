"""The ``surgpath`` command: one thin layer over the library (no algorithm lives here).

Each command family is a module in this package exposing ``register(reg)``; it adds its
sub-commands through :class:`Registry` and sets ``func`` (called with the parsed args,
returning an exit code).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from surgpath import __version__
from surgpath.errors import SurgpathInputError

# modules that contribute commands; a module that is missing is skipped (keeps the CLI
# usable while a family is being developed)
COMMAND_MODULES = (
    "surgpath.cli.data_cmds",
    "surgpath.cli.metrics_cmds",
    "surgpath.cli.synth_cmds",
    "surgpath.cli.skill_cmds",
    "surgpath.cli.transfer_cmds",
    "surgpath.cli.reference_cmds",
    "surgpath.cli.stream_cmds",
    "surgpath.cli.tracking_cmds",
    "surgpath.cli.video_cmds",
    "surgpath.cli.gui_cmds",
    "surgpath.cli.demo_cmds",
)

GROUP_HELP = {
    "synth": "generate synthetic data (trajectories, microscope videos)",
    "data": "inspect and export data sets (JIGSAWS, Cataract-LMM, CSV folders), resample paths",
}
GROUP_EPILOG = {
    "synth": """examples:
  surgpath synth trajectories data/ --n 40 --seed 0   # 8 surgeons x 5 capsulorhexis trials
  surgpath synth video eye.mp4 --seconds 10 --seed 1  # + eye.truth.csv ground-truth boxes
every subcommand has --help.
""",
    "data": """examples:
  surgpath data summary data/ --json                        # counts, channels, problems
  surgpath data summary /path/to/JIGSAWS --format jigsaws   # the original release layout
  surgpath data export /path/to/JIGSAWS --trial Knot_Tying_B001 --out b001.csv
  surgpath data resample eye.tool.csv --rate 30 --out eye.tool.30hz.csv  # 25 fps -> 30 Hz
every subcommand has --help.
""",
}


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr (exit code 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``surgpath ...: error: MESSAGE (see --help)`` on stderr and exit with 2.

        Parameters
        ----------
        message : str
            What argparse found wrong with the command line (one line, no trailing newline).
        """
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


class Registry:
    """Where command modules add their sub-commands."""

    def __init__(self, parser: argparse.ArgumentParser) -> None:
        self.parser = parser
        self.top = parser.add_subparsers(
            dest="command", metavar="COMMAND", parser_class=OneLineParser
        )
        self._groups: dict[str, argparse._SubParsersAction] = {}

    def command(
        self, name: str, help: str, description: str | None = None, epilog: str | None = None
    ) -> argparse.ArgumentParser:
        """Add a top-level command ``surgpath NAME``.

        Parameters
        ----------
        name : str
            The command's name on the command line.
        help : str
            One line for the ``surgpath --help`` listing; also the description when
            ``description`` is not given.
        description : str or None
            The text at the top of ``surgpath NAME --help`` (kept as written).
        epilog : str or None
            Text at the end of ``surgpath NAME --help``, e.g. examples (kept as written).

        Returns
        -------
        argparse.ArgumentParser
            The command's own parser, to add its arguments to and ``set_defaults(func=...)``.
        """
        return self.top.add_parser(
            name,
            help=help,
            description=description or help,
            epilog=epilog,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )

    def group_command(
        self,
        group: str,
        name: str,
        help: str,
        description: str | None = None,
        epilog: str | None = None,
    ) -> argparse.ArgumentParser:
        """Add ``surgpath GROUP NAME`` (e.g. ``synth video``), making the group on first use.

        A new group takes its help and examples from ``GROUP_HELP`` and ``GROUP_EPILOG``;
        ``surgpath GROUP`` alone prints the group's help on stderr and exits with 2.

        Parameters
        ----------
        group : str
            The command group (``synth``, ``data``, ...).
        name : str
            The sub-command's name within the group.
        help : str
            One line for the group's ``--help`` listing; also the description when
            ``description`` is not given.
        description : str or None
            The text at the top of ``surgpath GROUP NAME --help`` (kept as written).
        epilog : str or None
            Text at the end of ``surgpath GROUP NAME --help``, e.g. examples.

        Returns
        -------
        argparse.ArgumentParser
            The sub-command's own parser, to add its arguments to and set ``func`` on.
        """
        if group not in self._groups:
            gp = self.top.add_parser(
                group,
                help=GROUP_HELP.get(group, group),
                description=GROUP_HELP.get(group, group),
                epilog=GROUP_EPILOG.get(group),
                formatter_class=argparse.RawDescriptionHelpFormatter,
            )
            self._groups[group] = gp.add_subparsers(dest="subcommand", metavar="SUBCOMMAND")
            gp.set_defaults(func=lambda args, _gp=gp: (_gp.print_help(sys.stderr), 2)[1])
        return self._groups[group].add_parser(
            name,
            help=help,
            description=description or help,
            epilog=epilog,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )


def build_parser() -> argparse.ArgumentParser:
    """Build the ``surgpath`` argument parser, with every available command family.

    A family in ``COMMAND_MODULES`` whose module does not exist is skipped; any other
    import error is raised.

    Returns
    -------
    argparse.ArgumentParser
        The top-level parser (``--version`` and one sub-command per registered command).
    """
    parser = OneLineParser(
        prog="surgpath",
        description=(
            "surgpath: from a trainee's instrument motion to a suggested expert-like path.\n"
            "Start with `surgpath demo --quick`; every command has --help."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"surgpath {__version__}")
    reg = Registry(parser)
    for name in COMMAND_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as err:
            if err.name == name:
                continue
            raise
        mod.register(reg)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``surgpath`` command line and return its exit code.

    Input errors (:class:`~surgpath.errors.SurgpathInputError`) and file-system errors are
    printed as one line on stderr instead of a traceback.

    Parameters
    ----------
    argv : sequence of str or None
        The arguments after ``surgpath``; None reads them from ``sys.argv``.

    Returns
    -------
    int
        The command's own exit code (0 when it returned nothing), 2 for bad input, a
        missing command or an ``OSError``, 130 on Ctrl-C and 141 when the reader of
        stdout went away (a broken pipe).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # for the records (command_line)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        rc = func(args)
    except SurgpathInputError as err:
        print(f"surgpath: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("surgpath: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (e.g. `surgpath ... | head`): stop quietly, as Unix tools do;
        # stdout is pointed at devnull so the interpreter's final flush does not fail again
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        with contextlib.suppress(OSError, ValueError):
            os.dup2(devnull, sys.stdout.fileno())
        return 141
    except OSError as err:
        # the file system said no (a folder where a file must go, permissions, a full disk):
        # the user's to fix, so one line and exit 2 like any bad input, not a traceback
        where = " -> ".join(str(f) for f in (err.filename, err.filename2) if f is not None)
        what = err.strerror or str(err)
        print(f"surgpath: error: {where + ': ' if where else ''}{what}", file=sys.stderr)
        return 2
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
