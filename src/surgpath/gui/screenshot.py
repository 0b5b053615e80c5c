"""Screenshot mode: build the window offscreen, show a frame, save a PNG, exit."""

from __future__ import annotations

from pathlib import Path

from PySide6 import QtCore, QtGui

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import atomic_write_bytes


def grab_png(widget: QtCore.QObject) -> bytes:
    """Render a widget to PNG bytes.

    Parameters
    ----------
    widget : QWidget
        The widget to render (with its children), at its current size.

    Returns
    -------
    bytes
        The PNG file's contents.

    Raises
    ------
    SurgpathInputError
        When Qt cannot encode the image as PNG.
    """
    pixmap = widget.grab()  # type: ignore[attr-defined]
    data = QtCore.QByteArray()
    buf = QtCore.QBuffer(data)
    buf.open(QtCore.QIODevice.OpenModeFlag.WriteOnly)
    if not pixmap.save(buf, "PNG"):
        raise SurgpathInputError("could not encode the screenshot as PNG")
    buf.close()
    return bytes(data.data())


def render_screenshot(
    video: str | Path,
    out: str | Path,
    frame: int | None = None,
    session: str | Path | None = None,
    model: str | Path | None = None,
    suggested: str | Path | None = None,
    size: tuple[int, int] = (1500, 920),
) -> Path:
    """Render the main window with a video (and session, model, suggested path) to a PNG.

    Parameters
    ----------
    video : path
        The video to open.
    out : path
        The PNG to write (atomically).
    frame : int, optional
        The frame to show; default: where the session left off, else frame 0.
    session, model, suggested : path, optional
        A session file, a model folder, a suggested path CSV to show.
    size : (width, height)
        Window size in pixels.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    SurgpathInputError
        The video, session, model or suggested path could not be loaded (the message the window
        would have shown), or the PNG cannot be written.
    """
    from surgpath.gui.app import ensure_app
    from surgpath.gui.main_window import MainWindow

    out = Path(out)
    if out.suffix.lower() != ".png":
        raise SurgpathInputError("the screenshot must be a .png file", path=out)
    app = ensure_app(offscreen=True)
    settings = QtCore.QSettings(
        QtCore.QSettings.Format.IniFormat,
        QtCore.QSettings.Scope.UserScope,
        "surgpath",
        "surgpath-screenshot",
    )
    window = MainWindow(settings=settings, autosave=False, interactive=False)
    try:
        window.resize(*size)
        window.show()
        app.processEvents()
        steps = [(window.open_video, video)]
        if session is not None:
            steps.append((window.open_session, session))
        if model is not None:
            steps.append((window.load_model, model))
        if suggested is not None:
            steps.append((window.load_suggested, suggested))
        for fn, arg in steps:
            if not fn(arg):
                raise SurgpathInputError(window.last_message or f"could not load {arg}")
        window.wait_for_jobs()
        if frame is not None:
            if not 0 <= int(frame) < window.frame_count:
                raise SurgpathInputError(
                    f"--frame {frame} is outside the video (0..{window.frame_count - 1})"
                )
            window.seek(int(frame))
        app.processEvents()
        window.frame_view.fit()
        app.processEvents()
        png = grab_png(window)
        try:
            atomic_write_bytes(out, png)
        except OSError as err:
            raise SurgpathInputError(
                f"cannot write the screenshot: {err.strerror}", path=out
            ) from None
    finally:
        window.close()
        window.deleteLater()
        app.processEvents()
    return out


def qimage_of(path: str | Path) -> QtGui.QImage:
    """Read a PNG back (tests).

    Parameters
    ----------
    path : str or Path
        The image file.

    Returns
    -------
    QImage
        The image; a null ``QImage`` (``isNull()``) when the file cannot be read.
    """
    return QtGui.QImage(str(path))
