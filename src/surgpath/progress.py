"""Progress reporting that the library can use without knowing about a terminal.

Library functions doing long work accept ``progress: ProgressCallback | None``; it is
called as ``progress(done, total, message)``. The CLI turns it into a rich bar on stderr,
the GUI into a progress bar widget.
"""

from __future__ import annotations

from collections.abc import Callable

ProgressCallback = Callable[[int, int, str], None]


def report(progress: ProgressCallback | None, done: int, total: int, message: str = "") -> None:
    """Call ``progress`` if one is given.

    Parameters
    ----------
    progress : callable or None
        ``progress(done, total, message)``; None does nothing.
    done : int
        Units of work finished.
    total : int
        Units of work in all.
    message : str
        What is being done.
    """
    if progress is not None:
        progress(done, total, message)
