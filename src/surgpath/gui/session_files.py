"""Opening videos and sessions, saving sessions, recent files, drag and drop.

The session itself (boxes, undo, autosave) is
:class:`surgpath.tracking.session.TrackingSession`; this module only finds, opens and saves
its files for the window and remembers recent videos and last positions in the settings.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from pathlib import Path
from typing import Any

from PySide6 import QtGui, QtWidgets

from surgpath.errors import SurgpathInputError
from surgpath.gui.target_panel import TARGETS
from surgpath.tracking.frame_times import intervals_ms

MAX_RECENT = 10
#: Decoded frames the GUI's reader keeps (720x576: 1.2 MB each): stepping back is free.
READER_CACHE_FRAMES = 128


def default_session_path(video: str | Path) -> Path:
    """Give where the session of ``video`` is autosaved: ``<stem>.session.json`` beside it.

    Parameters
    ----------
    video : str or Path
        The video file.

    Returns
    -------
    Path
        In the video's folder (the file need not exist).
    """
    v = Path(video)
    return v.with_name(v.stem + ".session.json")


class SessionFilesMixin:
    """Video and session files (mixed into :class:`~surgpath.gui.main_window.MainWindow`)."""

    def _choose_video(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self,
            "Open video",
            str(self._last_dir()),
            "Videos (*.mp4 *.avi *.mov *.mkv *.m4v *.mpg *.mpeg *.wmv);;All files (*)",
        )
        if path:
            self.open_video(path)

    def _last_dir(self) -> Path:
        return Path(str(self.settings.value("last_dir", str(Path.home()))))

    def open_video(self, path: str | os.PathLike[str]) -> bool:
        """Open a video and its session; on failure show why and keep what was open.

        The session is the file last saved or opened for this video (File > Save session
        as, File > Open session; remembered in the settings) when it still exists and is
        this video's, else the autosaved ``<stem>.session.json`` beside it; the status bar
        says which file was loaded. An autosaved session that cannot be used is left
        untouched and the session is saved under another name (the user is told); the pupil
        diameter and the last position are restored for this video. A truncated video
        (fewer frames decode than its container declares) is opened only if the user
        agrees to open the frames that decode. Refused while a job runs.

        Parameters
        ----------
        path : str or PathLike
            The video file.

        Returns
        -------
        bool
            True when the video is open.
        """
        from surgpath.tracking.video import VideoReader

        path = Path(path)
        if self.runner.busy:
            self._message("Busy", "Wait for the running job to finish (or cancel it) first.")
            return False
        try:
            # a truncated file opens here with the frames that decode: the user is asked
            reader = VideoReader(path, cache_size=READER_CACHE_FRAMES, allow_truncated=True)
        except SurgpathInputError as err:
            self._message("Cannot open video", str(err))
            return False
        except Exception as err:  # e.g. a decoder crash on a damaged file
            self._message("Cannot open video", f"{path}: {type(err).__name__}: {err}")
            return False
        if reader.truncated and not self._open_truncated(reader):
            reader.close()
            return False
        try:
            first = reader.read(0)
        except SurgpathInputError as err:
            reader.close()
            self._message("Cannot open video", str(err))
            return False
        except Exception as err:  # e.g. a decoder crash on a damaged file
            reader.close()
            self._message("Cannot open video", f"{path}: {type(err).__name__}: {err}")
            return False
        session, note, loaded_from = self._session_for(path)
        if session is None:
            reader.close()
            return False
        self.pause()
        if self.reader is not None:
            self._remember_position()
            self.reader.close()
        self.reader, self.session, self.video_path = reader, session, path
        self.frame_count, self.fps = int(reader.frame_count), float(reader.fps)
        # the frame shown is the new video's first (read above) until the seek below: the
        # views refreshed before it must not read the old video's frame (past a shorter
        # video's end)
        self.current_frame = 0
        self.trajectory = self.suggested = None
        self.assessment = self.suggested_assessment = None
        self.unsaved_error = None
        self.plots.set_suggested(None)
        self.skill_panel.set_summary("")  # a suggested path belongs to the video it was for
        self._show_assessment()
        self.current_image = first
        for w in (self.slider, self.frame_spin):
            w.blockSignals(True)
            w.setRange(0, max(self.frame_count - 1, 0))
            w.blockSignals(False)
        self.frame_label.setText(f"/ {self.frame_count - 1}")
        self.timeline.set_frame_count(self.frame_count)
        self.duration = float(reader.duration)
        self.plots.set_duration(self.duration)
        self.setWindowTitle(f"surgpath: {path.name}")
        self._add_recent(path)
        self.settings.setValue("last_dir", str(path.parent))
        for t in TARGETS:
            cfg = session.config(t)
            self.target_controls[t].set_config(cfg.tracker, cfg.reflections)
        diameter_note = self._restore_diameter(path)
        self.frame_view.fit()
        self.refresh_session_views()
        start = self._saved_position(path)
        self.seek(start if 0 <= start < self.frame_count else 0, force=True)
        if note:
            self._message("Session", note, QtWidgets.QMessageBox.Icon.Information)
        truncated = (
            f" (truncated: {self.frame_count} of the {reader.declared_frame_count} declared)"
            if reader.truncated
            else ""
        )
        loaded = "" if loaded_from is None else f"; session from {_shown_path(loaded_from, path)}"
        rate = f"{self.fps:g} fps"
        if reader.variable_rate:  # the plots and the clock run on the frames' own times
            low, _, high = intervals_ms(reader.frame_times)
            rate += f" on average (variable: frames {low:g}-{high:g} ms apart)"
        self.statusBar().showMessage(
            f"{path.name}: {reader.width}x{reader.height}, {rate}, "
            f"{self.frame_count} frames{truncated}; pupil = {diameter_note}{loaded}",
            8000,
        )
        self._update_enabled()
        return True

    def _open_truncated(self, reader: Any) -> bool:
        """Ask whether to open the frames of a truncated video that decode; True if agreed.

        When agreed, every later reader of the file in this process (the session's, the
        tracking's) opens it with those frames too
        (:func:`~surgpath.tracking.video.allow_truncated_video`). Without message boxes
        (screenshot mode) nobody can agree: the video is not opened and the message says so.
        """
        from surgpath.tracking.video import allow_truncated_video

        n, declared, name = reader.frame_count, reader.declared_frame_count, reader.path.name
        question = (
            f"{name} is truncated (cut short or damaged): its container declares {declared} "
            f"frames, but only {n} of the {declared} frames can be decoded.\n\n"
            f"Open those {n} frames? (The rest of the video is not there; re-export the file "
            "to get it back.)"
        )
        if not self.interactive:
            self._message(
                "Cannot open video",
                f"{reader.path}: truncated video: only {n} of the {declared} frames can be "
                "decoded; not opened: screenshot mode cannot ask whether to open those (open "
                "it in `surgpath gui` and agree, or re-export it)",
            )
            return False
        buttons = QtWidgets.QMessageBox.StandardButton
        answer = QtWidgets.QMessageBox.question(
            self, "Truncated video", question, buttons.Yes | buttons.No, buttons.No
        )
        if answer != buttons.Yes:
            self.statusBar().showMessage(f"{name} not opened (truncated: {n} of {declared})", 8000)
            return False
        allow_truncated_video(reader.path)
        return True

    def _session_for(self, video: Path) -> tuple[Any, str | None, Path | None]:
        """The session of ``video``, a note for the user and the file it was loaded from.

        The file last saved or opened for this video when it is still there and this
        video's (:meth:`_remembered_session`), else the autosaved one beside the video,
        else a new session (loaded from: None). Without autosave, the autosaved file
        beside the video is still loaded when :attr:`read_autosaved` is set (screenshot
        mode), only read: nothing is written to it or beside it.
        """
        from surgpath.tracking.session import TrackingSession

        note = None
        beside = default_session_path(video)
        autosave_path = beside if self.autosave else None
        read_beside = self.autosave or getattr(self, "read_autosaved", False)
        try:
            if autosave_path is not None:
                remembered = self._remembered_session(video)
                if remembered is not None:
                    return remembered, None, remembered.autosave_path
            if read_beside and beside.is_file():
                try:
                    s = TrackingSession.load(beside, video_path=video, autosave=self.autosave)
                    return s, None, beside
                except SurgpathInputError as err:
                    alt = video.with_name(f"{video.stem}.{_short_hash(video)}.session.json")
                    note = f"The session file beside the video was not used ({err})" + (
                        f"; it is left untouched and this video's session is saved to {alt.name}."
                        if self.autosave
                        else "."
                    )
                    if alt.is_file():
                        with contextlib.suppress(SurgpathInputError):
                            alt_session = TrackingSession.load(
                                alt, video_path=video, autosave=self.autosave
                            )
                            return alt_session, note, alt
                    if self.autosave:
                        autosave_path = alt
            try:
                return TrackingSession(video, autosave=autosave_path), note, None
            except OSError as err:
                note = (
                    f"Cannot autosave beside the video ({err.strerror}); the session is not "
                    "saved until you use File > Save session as."
                )
                return TrackingSession(video), note, None
        except SurgpathInputError as err:
            self._message("Cannot open video", str(err))
            return None, None, None

    def _remembered_session(self, video: Path) -> Any:
        """The session file last saved or opened for ``video``, loaded; None if there is none.

        None also when the file is gone or is not this video's session any more (another
        video's, or no session at all): then it is forgotten and the video gets its
        autosaved session beside it, as when none was remembered.
        """
        from surgpath.tracking.session import TrackingSession

        key = f"sessions/{_settings_key(video)}"
        value = self.settings.value(key, None)
        if not value:
            return None
        path = Path(str(value))
        if path == default_session_path(video).resolve():
            return None  # the default file: loaded (or not) as it always is
        if not path.is_file():
            self.settings.remove(key)
            return None
        try:
            return TrackingSession.load(path, video_path=video)
        except SurgpathInputError:
            self.settings.remove(key)
            return None

    def _remember_session(self, path: str | os.PathLike[str]) -> None:
        """Remember ``path`` as the session file of the open video (see :meth:`open_video`)."""
        if self.video_path is not None:
            key = f"sessions/{_settings_key(self.video_path)}"
            self.settings.setValue(key, str(Path(path).resolve()))

    def _restore_diameter(self, video: Path) -> str:
        """Set the pupil diameter for ``video`` and say where it came from.

        The one the session records (set in this tool or by ``surgpath track
        --pupil-diameter-mm``: a colleague opening the session scales as its author did),
        else the video's own sidecar (a synthetic video's true pupil size), else the value
        last set for this video (kept in the settings, per video, as the position), else
        one set while no video was open (then kept for this video), else
        :data:`~surgpath.tracking.kinematics.CORNEAL_DIAMETER_MM`: never the previous
        video's.
        """
        from surgpath.tracking.kinematics import CORNEAL_DIAMETER_MM, check_pupil_diameter
        from surgpath.tracking.render import rendered_pupil_diameter_mm

        key = f"diameters/{_settings_key(video)}"
        chosen, self._diameter_before_video = getattr(self, "_diameter_before_video", None), None
        recorded = None if self.session is None else self.session.pupil_diameter_mm
        value, source = recorded, "as recorded in the session"
        if value is None:
            value, source = rendered_pupil_diameter_mm(video), "from the video's sidecar"
        if value is None:
            saved = self.settings.value(key, None)
            try:
                value = check_pupil_diameter(saved)  # type: ignore[arg-type]
                source = "as last set for this video"
            except SurgpathInputError:
                value = None
        if value is None and chosen is not None:  # set before any video was open
            value, source = chosen, "as set before opening it"
            self.settings.setValue(key, float(chosen))
        if value is None:
            value = CORNEAL_DIAMETER_MM
            source = "the default, the mean corneal diameter: set it for this video"
        self._restoring_diameter = True
        try:
            self.diameter_spin.setValue(float(value))
        finally:
            self._restoring_diameter = False
        # the box shows 0.01 mm; the scale keeps the value itself (a sidecar's 7.98011 mm),
        # so the export is the one `surgpath track` writes for the same boxes
        self._diameter_exact = (float(self.diameter_spin.value()), float(value))
        self.plot_options = dataclasses.replace(
            self.plot_options, pupil_diameter_mm=self._diameter_mm()
        )
        return f"{self._diameter_mm():g} mm ({source})"

    def _diameter_edited(self, value: float) -> None:
        """Remember a diameter the user set, for this video (see :meth:`_restore_diameter`)."""
        if getattr(self, "_restoring_diameter", False):
            return
        self._diameter_exact = None  # the user's value, as the box shows it
        if self.video_path is None:  # for the first video opened (one without its own)
            self._diameter_before_video = float(value)
        else:
            self.settings.setValue(f"diameters/{_settings_key(self.video_path)}", float(value))
        if self.session is not None:  # the session records it (undoable), for whoever opens it
            self._guard(
                lambda: self.session.set_pupil_diameter(float(value)),
                "Cannot set the pupil diameter",
            )

    def _sync_diameter(self) -> None:
        """Show the session's pupil diameter again after an undo or redo may have changed it."""
        if self.session is None or self.video_path is None:
            return
        recorded = self.session.pupil_diameter_mm
        if recorded is None or recorded != self._diameter_mm():
            self._restore_diameter(self.video_path)

    def _saved_position(self, video: Path) -> int:
        value = self.settings.value(f"positions/{_settings_key(video)}", 0)
        try:
            return int(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            return 0

    def _remember_position(self) -> None:
        if self.video_path is not None:
            self.settings.setValue(
                f"positions/{_settings_key(self.video_path)}", self.current_frame
            )

    def _add_recent(self, path: Path) -> None:
        recent = [p for p in self.recent_files() if Path(p) != path.resolve()]
        recent.insert(0, str(path.resolve()))
        self.settings.setValue("recent", recent[:MAX_RECENT])

    def recent_files(self) -> list[str]:
        """List the recently opened videos, newest first (from the settings).

        Returns
        -------
        list of str
            Absolute paths, at most ``MAX_RECENT``; empty when none are kept.
        """
        value = self.settings.value("recent", [])
        if isinstance(value, str):
            value = [value]
        return [str(v) for v in (value or [])]

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        files = self.recent_files()
        for p in files:
            act = self.recent_menu.addAction(p)
            act.triggered.connect(lambda checked=False, p=p: self.open_video(p))
        if not files:
            self.recent_menu.addAction("(none)").setEnabled(False)

    def dragEnterEvent(self, event: QtGui.QDragEnterEvent) -> None:
        """Accept a drag that carries files or URLs (Qt override)."""
        if event.mimeData().hasUrls():
            event.acceptProposedAction()

    def dropEvent(self, event: QtGui.QDropEvent) -> None:
        """Open the first local file dropped (Qt override).

        A ``.json`` is opened as a session, a ``.csv`` as a suggested path, anything else
        as a video.
        """
        urls = [u.toLocalFile() for u in event.mimeData().urls() if u.isLocalFile()]
        if not urls:
            return
        event.acceptProposedAction()
        path = Path(urls[0])
        if path.suffix.lower() == ".json":
            self.open_session(path)
        elif path.suffix.lower() == ".csv":
            self.load_suggested(path)
        else:
            self.open_video(path)

    def _choose_session(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self, "Open tracking session", str(self._last_dir()), "Sessions (*.json);;All files (*)"
        )
        if path:
            self.open_session(path)

    def open_session(self, path: str | os.PathLike[str]) -> bool:
        """Open a saved session (of the open video, or of the video it names).

        A session of another video than the open one is refused with a message; nothing
        changes. Later changes are autosaved to ``path``, and opening the video again loads
        this file (:meth:`open_video`). Refused while a job runs.

        Parameters
        ----------
        path : str or PathLike
            The session JSON file.

        Returns
        -------
        bool
            True when the session is open; False when it was refused or could not be read
            (a message says why).
        """
        from surgpath.tracking.session import TrackingSession
        from surgpath.tracking.video import TruncatedVideoError

        path = Path(path)
        if self.runner.busy:
            self._message("Busy", "Wait for the running job to finish first.")
            return False
        try:
            try:
                session = TrackingSession.load(path, video_path=self.video_path, autosave=True)
            except TruncatedVideoError as err:
                # the session's video is truncated: ask as on opening it, then load again
                if self.video_path is not None or err.path is None:
                    raise
                if not self.open_video(err.path):
                    return False
                session = TrackingSession.load(path, video_path=self.video_path, autosave=True)
        except SurgpathInputError as err:
            self._message("Cannot open session", str(err))
            return False
        if self.video_path is None:
            if not self.open_video(session.video_path):
                return False
        self.session = session
        self.unsaved_error = None
        self._sync_config_controls()
        diameter_note = self._restore_diameter(self.video_path)
        self.refresh_session_views()
        last = max([f for t in TARGETS for f in session.manual_frames(t)] or [0])
        self.seek(self._saved_position(self.video_path) or last)
        self._remember_session(path)  # opened with this video from now on
        self.statusBar().showMessage(
            f"session {path}: changes are saved there; pupil = {diameter_note}", 8000
        )
        return True

    def _save_session_as(self) -> None:
        if self.session is None:
            return
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Save session as", str(self._last_dir() / "session.json"), "Sessions (*.json)"
        )
        if path:
            self.save_session_as(path)

    def save_session_as(self, path: str | os.PathLike[str]) -> bool:
        """Save the session to ``path`` and keep autosaving there.

        The status bar says where it was saved, and the file is remembered as this video's
        session: opening the video again loads it (:meth:`open_video`), not the older
        ``<stem>.session.json`` beside the video. On failure a message says why and the
        session keeps its previous autosave file.

        Parameters
        ----------
        path : str or PathLike
            The session JSON file to write.

        Returns
        -------
        bool
            True when the session was saved; False without a session or on failure.
        """
        if self.session is None:
            return False
        old = self.session.autosave_path
        try:
            self.session.autosave_path = None
            self.session.save(path)
        except (OSError, SurgpathInputError) as err:
            self.session.autosave_path = old
            self._message("Cannot save the session", f"{path}: {err}")
            return False
        self.unsaved_error = None
        self._remember_session(path)
        self.statusBar().showMessage(
            f"session saved to {Path(path).resolve()}; later changes are saved there, and "
            "opening this video again loads it",
            10000,
        )
        return True


def _shown_path(path: Path, video: Path) -> str:
    """``path`` as the status bar shows it: its name beside the video, else in full."""
    path = Path(path)
    return path.name if path.resolve().parent == video.resolve().parent else str(path.resolve())


def _settings_key(video: Path) -> str:
    return str(video.resolve()).replace("/", "|").replace("\\", "|")


def _short_hash(video: Path) -> str:
    from surgpath.io_utils import sha256_file

    return sha256_file(video)[:10]
