"""Long work (tracking, skill assessment, path construction) off the GUI thread.

A :class:`Job` wraps a library call that takes a progress callback and a cancel test; a
:class:`JobRunner` runs one job at a time in a ``QThread`` and forwards its signals to the GUI
thread (queued connections), so the window stays responsive.
"""

from __future__ import annotations

import sys
import threading
import traceback
from collections.abc import Callable
from typing import Any

from PySide6 import QtCore

from surgpath.errors import SurgpathInputError
from surgpath.progress import ProgressCallback

JobFunction = Callable[[ProgressCallback, threading.Event], Any]


class JobCancelled(Exception):
    """Raised inside a job function to stop early when its cancel event is set."""


class Job(QtCore.QObject):
    """One piece of long work.

    Parameters
    ----------
    name : str
        What it does, for the status bar (``"tracking"``).
    fn : callable
        ``fn(progress, cancel_event) -> result``: call ``progress(done, total, message)`` as it
        goes and stop early when ``cancel_event.is_set()``.

    Signals
    -------
    progress(int, int, str)
        Forwarded from the library's progress callback.
    succeeded(object)
        The function's result.
    failed(str)
        A one-line message (a :class:`SurgpathInputError`'s text, an ``OSError``'s (a file
        that cannot be read or written: no traceback), or, for a bug, the exception's).
    cancelled()
        The job stopped because :meth:`cancel` was called: the function raised
        :class:`JobCancelled`. A function that returns a result is ``succeeded`` only, even
        when the cancel came late (it says in its result whether that is partial), so a job
        never reports both.
    done()
        Always emitted last.
    """

    progress = QtCore.Signal(int, int, str)
    succeeded = QtCore.Signal(object)
    failed = QtCore.Signal(str)
    cancelled = QtCore.Signal()
    done = QtCore.Signal()

    def __init__(self, name: str, fn: JobFunction) -> None:
        super().__init__()
        self.name = name
        self._fn = fn
        self.cancel_event = threading.Event()

    def cancel(self) -> None:
        """Ask the job to stop (it stops at its next progress step)."""
        self.cancel_event.set()

    def _progress(self, done: int, total: int, message: str = "") -> None:
        self.progress.emit(int(done), int(total), str(message))

    @QtCore.Slot()
    def run(self) -> None:
        """Run the function (in the worker thread) and emit the outcome."""
        try:
            result = self._fn(self._progress, self.cancel_event)
        except JobCancelled:
            self.cancelled.emit()
        except SurgpathInputError as err:
            self.failed.emit(str(err))
        except OSError as err:  # a file problem, not a bug: one line, no traceback
            where = f"{err.filename}: " if err.filename else ""
            self.failed.emit(f"{self.name} failed: {where}{err.strerror or err}")
        except Exception as err:  # a bug must reach the user, not kill the thread silently
            traceback.print_exc(file=sys.stderr)
            self.failed.emit(f"{self.name} failed: {type(err).__name__}: {err}")
        else:  # a result: the function decides whether a late cancel made it partial
            self.succeeded.emit(result)
        finally:
            self.done.emit()


class JobRunner(QtCore.QObject):
    """Runs one :class:`Job` at a time in its own ``QThread``.

    Signals
    -------
    busyChanged(bool)
        True when a job starts, False when it has finished and its thread has stopped.
    """

    busyChanged = QtCore.Signal(bool)

    def __init__(self, parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        self._thread: QtCore.QThread | None = None
        self._job: Job | None = None
        self._callbacks: dict[str, Callable[..., Any] | None] = {}

    @property
    def busy(self) -> bool:
        """Whether a job is running.

        Returns
        -------
        bool
            True from :meth:`start` until the job's thread has stopped.
        """
        return self._job is not None

    @property
    def job(self) -> Job | None:
        """The running job, if any.

        Returns
        -------
        Job or None
            None when no job is running.
        """
        return self._job

    def start(
        self,
        job: Job,
        on_progress: Callable[[int, int, str], Any] | None = None,
        on_success: Callable[[Any], Any] | None = None,
        on_failure: Callable[[str], Any] | None = None,
        on_cancel: Callable[[], Any] | None = None,
    ) -> bool:
        """Start ``job`` in a new thread; False (nothing started) when one is already running.

        The callbacks run in the GUI thread (the job's signals are queued to this runner),
        so they may touch widgets; plain functions and lambdas are safe.

        Parameters
        ----------
        job : Job
            The work.
        on_progress, on_success, on_failure, on_cancel : callable, optional
            Called with ``(done, total, message)``, the result, the error message, nothing.

        Returns
        -------
        bool
            True when the job was started; False when another job is still running.
        """
        if self._job is not None:
            return False
        self._callbacks = {
            "progress": on_progress,
            "success": on_success,
            "failure": on_failure,
            "cancel": on_cancel,
        }
        queued = QtCore.Qt.ConnectionType.QueuedConnection
        job.progress.connect(self._relay_progress, queued)
        job.succeeded.connect(self._relay_success, queued)
        job.failed.connect(self._relay_failure, queued)
        job.cancelled.connect(self._relay_cancel, queued)
        thread = QtCore.QThread()
        thread.setObjectName(f"surgpath-{job.name}")
        job.moveToThread(thread)
        thread.started.connect(job.run)
        # direct: quit() is thread-safe, and a queued quit would wait for the GUI thread (a
        # deadlock when the GUI thread blocks in wait())
        job.done.connect(thread.quit, QtCore.Qt.ConnectionType.DirectConnection)
        thread.finished.connect(self._finished, queued)
        self._thread, self._job = thread, job
        self.busyChanged.emit(True)
        thread.start()
        return True

    def _call(self, name: str, *args: Any) -> None:
        fn = self._callbacks.get(name)
        if fn is not None:
            fn(*args)

    @QtCore.Slot(int, int, str)
    def _relay_progress(self, done: int, total: int, message: str) -> None:
        self._call("progress", done, total, message)

    @QtCore.Slot(object)
    def _relay_success(self, result: Any) -> None:
        self._call("success", result)

    @QtCore.Slot(str)
    def _relay_failure(self, message: str) -> None:
        self._call("failure", message)

    @QtCore.Slot()
    def _relay_cancel(self) -> None:
        self._call("cancel")

    def cancel(self) -> None:
        """Ask the running job to stop."""
        if self._job is not None:
            self._job.cancel()

    def wait(self, ms: int = 30000) -> bool:
        """Block until the running job's thread has stopped (for shutdown and tests).

        Events already posted to this thread (the job's queued signals) are then
        delivered, so the callbacks given to :meth:`start` have run.

        Parameters
        ----------
        ms : int
            The longest wait, in milliseconds.

        Returns
        -------
        bool
            True when no job was running or its thread stopped in time; False on timeout.
        """
        if self._thread is None:
            return True
        ok = self._thread.wait(ms)
        QtCore.QCoreApplication.sendPostedEvents()
        return bool(ok)

    @QtCore.Slot()
    def _finished(self) -> None:
        thread, job = self._thread, self._job
        self._thread, self._job = None, None
        self._callbacks = {}
        if job is not None:
            job.deleteLater()
        if thread is not None:
            thread.deleteLater()
        self.busyChanged.emit(False)
