"""Screenshot mode: build the window offscreen, show a frame, save a PNG, exit."""

from __future__ import annotations

from pathlib import Path

from PySide6 import QtCore, QtGui

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import atomic_write_bytes

#: The PNG text chunk every screenshot carries (key, value prefix): how an earlier
#: screenshot is recognised (:func:`earlier_screenshot`) and may be replaced.
SOFTWARE_KEY = "Software"
SOFTWARE_MARK = "surgpath"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def earlier_screenshot(path: Path) -> str:
    """Whether ``path`` is an earlier ``surgpath gui --screenshot`` (an ``earlier`` test of
    :func:`surgpath.output_files.check_output_file`).

    Parameters
    ----------
    path : Path
        An existing file.

    Returns
    -------
    str
        ``""`` for a PNG whose ``Software`` text chunk surgpath wrote, else why not.
    """
    from surgpath.output_files import earlier_with_prefix

    mark = f"{SOFTWARE_KEY}\x00{SOFTWARE_MARK}".encode()
    return earlier_with_prefix(PNG_SIGNATURE, mark, "a surgpath screenshot")(path)


def check_screenshot_out(
    out: str | Path,
    video: str | Path,
    session: str | Path | None = None,
    suggested: str | Path | None = None,
) -> Path:
    """Refuse, before the window is built, a screenshot path that would replace another file.

    The PNG must be a ``.png``, not an input (the video, the files beside a synthetic
    video, the session, the suggested path), not a dataset's trial, and an existing file
    only when it is an earlier screenshot (:func:`earlier_screenshot`).

    Parameters
    ----------
    out : str or Path
        The PNG to write.
    video : str or Path
        The video shown.
    session, suggested : str or Path, optional
        The session file and the suggested path shown.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    SurgpathInputError
        One line naming ``out`` and what it would replace.
    """
    from surgpath.output_files import check_output_file
    from surgpath.tracking.render import video_output_paths

    inputs: list[tuple[str | Path, str]] = [(video, "the video")]
    beside = video_output_paths(video)
    inputs += [(beside[k], f"the video's {k.replace('_', ' ')}") for k in beside if k != "video"]
    if session is not None:
        inputs.append((session, "the session file"))
    if suggested is not None:
        inputs.append((suggested, "the suggested path"))
    return check_output_file(
        out,
        "surgpath screenshot",
        inputs=inputs,
        earlier=earlier_screenshot,
        suffixes=(".png",),
        flag="--screenshot",
    )


def grab_png(widget: QtCore.QObject) -> bytes:
    """Render a widget to PNG bytes, marked as surgpath's (a ``Software`` text chunk).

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
    from surgpath import __version__

    image = widget.grab().toImage()  # type: ignore[attr-defined]
    # short: Qt compresses a text over 40 characters (a zTXt chunk, the mark unreadable)
    image.setText(SOFTWARE_KEY, f"{SOFTWARE_MARK} {__version__} gui")
    data = QtCore.QByteArray()
    buf = QtCore.QBuffer(data)
    buf.open(QtCore.QIODevice.OpenModeFlag.WriteOnly)
    if not image.save(buf, "PNG"):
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
        The PNG to write (atomically); an existing file only when it is an earlier
        screenshot (:func:`check_screenshot_out`).
    frame : int, optional
        The frame to show; default: where the session left off, else frame 0.
    session, model, suggested : path, optional
        A session file, a model folder, a suggested path CSV to show. Without ``session``,
        the session autosaved beside the video (``<stem>.session.json``) is shown when it
        is this video's, as the window opens it; it is only read, never written.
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
        would have shown), or the PNG cannot be written or would replace another file.
    """
    from surgpath.gui.app import ensure_app
    from surgpath.gui.main_window import MainWindow

    out = check_screenshot_out(out, video, session, suggested)
    app = ensure_app(offscreen=True)
    settings = QtCore.QSettings(
        QtCore.QSettings.Format.IniFormat,
        QtCore.QSettings.Scope.UserScope,
        "surgpath",
        "surgpath-screenshot",
    )
    # the video's autosaved session (<stem>.session.json) is shown, as the window opens it,
    # when no --session is given; it is only read (no autosave from a screenshot)
    window = MainWindow(
        settings=settings, autosave=False, interactive=False, read_autosaved=session is None
    )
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
