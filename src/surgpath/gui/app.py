"""Starting the desktop tool: the ``QApplication`` and the main window."""

from __future__ import annotations

import importlib
import os
import sys
import threading
from pathlib import Path

from PySide6 import QtCore, QtWidgets

APP_NAME = "surgpath"
ORG_NAME = "surgpath"

#: Modules the window needs once a video is open (the kinematics' filters), imported on
#: first use so that the window shows at once: 1-2 s on a 2-core machine, mostly
#: ``scipy.signal``.
WARM_MODULES = ("scipy.signal", "scipy.ndimage")


def ensure_app(offscreen: bool = False) -> QtWidgets.QApplication:
    """The running ``QApplication``, created if needed.

    Parameters
    ----------
    offscreen : bool
        Render without a display (``QT_QPA_PLATFORM=offscreen``); only effective before the
        application exists.

    Returns
    -------
    QApplication
    """
    app = QtWidgets.QApplication.instance()
    if app is None:
        if offscreen:
            os.environ["QT_QPA_PLATFORM"] = "offscreen"
        QtCore.QCoreApplication.setOrganizationName(ORG_NAME)
        QtCore.QCoreApplication.setApplicationName(APP_NAME)
        app = QtWidgets.QApplication(sys.argv[:1])
        import pyqtgraph as pg

        pg.setConfigOptions(antialias=False, foreground=(220, 220, 220))
    return app  # type: ignore[return-value]


def warm_imports(modules: tuple[str, ...] = WARM_MODULES) -> threading.Thread:
    """Import ``modules`` in a background thread, while the user picks a video.

    The window imports them on first use (the first video opened); started once the
    window shows, the import is done by the time a file is chosen, and the first open
    no longer waits for it. A module the window asks for meanwhile waits for this import
    to finish (Python's import lock), as it would have waited for its own.

    Parameters
    ----------
    modules : tuple of str
        Module names.

    Returns
    -------
    threading.Thread
        Started (not a daemon: an import is not cut off at exit).
    """

    def run() -> None:
        for name in modules:
            try:
                importlib.import_module(name)
            except ImportError:  # the window then says so where it needs the module
                pass

    thread = threading.Thread(target=run, name="surgpath-warm-imports")
    thread.start()
    return thread


def run_gui(
    video: str | Path | None = None,
    session: str | Path | None = None,
    model: str | Path | None = None,
    suggested: str | Path | None = None,
) -> int:
    """Open the main window (optionally with a video, session, model, suggested path) and run.

    Problems with the files given are shown in message boxes; the window stays open.

    Parameters
    ----------
    video : str, Path or None
        A video to open (its autosaved session, if any, comes with it).
    session : str, Path or None
        A saved tracking session to open, after the video.
    model : str, Path or None
        A skill model folder (from ``surgpath train``) for the skill view.
    suggested : str, Path or None
        A suggested path CSV (from ``surgpath suggest``) to show beside the trainee's.

    Returns
    -------
    int
        The event loop's exit code.
    """
    app = ensure_app()
    from surgpath.gui.main_window import MainWindow

    window = MainWindow()
    window.resize(1500, 920)
    window.show()
    warm_imports()
    if video is not None:
        window.open_video(video)
    if session is not None:
        window.open_session(session)
    if model is not None:
        window.load_model(model)
    if suggested is not None:
        window.load_suggested(suggested)
    return int(app.exec())
