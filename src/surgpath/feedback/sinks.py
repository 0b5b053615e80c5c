"""Where stream messages go: JSON lines on stdout or a file, UDP datagrams, a TCP server.

Every sink takes one already-serialised message (a JSON text without the newline) per
:meth:`send` call and **never blocks the streamer**:

- :class:`TextStreamSink` (stdout): a writer thread drains a bounded queue; when the reader
  of the pipe is too slow and the queue is full, new messages are dropped (a note when that
  starts, counted). At :meth:`~TextStreamSink.close` the writer gets at most
  ``close_timeout`` seconds (2 s) for what is still queued; what it could not write then is
  counted ``unsent`` (``sent + dropped + unsent`` = the messages offered). On a POSIX file
  descriptor it writes with ``select`` and ``os.write``, so a stalled reader never blocks the
  process (nor its exit).
- :class:`FileSink`: JSON lines written to a temporary file beside the destination, renamed
  onto it when the stream stops (atomic, with the usual file mode, as
  :func:`surgpath.io_utils.atomic_open`: a reader never sees half a file; for live consumers
  use UDP or TCP); :meth:`FileSink.abort` discards it when the stream fails.
- :class:`UdpSink`: one datagram per message, fire-and-forget (a non-blocking socket; a full
  buffer or an absent receiver counts a drop; a message over the datagram limit is dropped
  with a note).
- :class:`TcpServerSink`: a server any number of display clients connect to; each gets every
  message as a JSON line from the moment it connects. Sockets are non-blocking with a bounded
  per-client backlog: a client that falls behind (a message of its still waiting, in the
  server's backlog or unacknowledged in the kernel's send queue, for more than ``max_lag``
  seconds, or a backlog over ``max_backlog`` bytes) or disconnects is dropped with a
  one-line note, the others go on.

Addresses default to loopback (127.0.0.1); :func:`parse_host_port` reads ``HOST:PORT``.
"""

from __future__ import annotations

import contextlib
import math
import os
import queue
import select
import selectors
import socket
import struct
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol, TextIO, runtime_checkable

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import atomic_open

LOOPBACK = "127.0.0.1"
Note = Callable[[str], None]


def stderr_note(message: str) -> None:
    """Print a one-line note on stderr (the default ``note`` of the sinks).

    Parameters
    ----------
    message : str
        The note; printed as ``surgpath: <message>`` and flushed at once.
    """
    print(f"surgpath: {message}", file=sys.stderr, flush=True)


def parse_host_port(
    text: str, default_host: str = LOOPBACK, allow_zero: bool = False
) -> tuple[str, int]:
    """Parse ``HOST:PORT`` or ``PORT`` (host defaults to loopback) and resolve the host.

    Parameters
    ----------
    text : str
        ``"127.0.0.1:9000"``, ``"localhost:9000"`` or ``"9000"``.
    default_host : str
        Host used when only a port is given.
    allow_zero : bool
        Accept port 0 (a server's "any free port").

    Returns
    -------
    (host, port) : (str, int)
        ``host`` as an IPv4 address.

    Raises
    ------
    SurgpathInputError
        Not ``HOST:PORT``, port not an integer in range, or a host that does not resolve.

    Examples
    --------
    >>> parse_host_port("127.0.0.1:9000")
    ('127.0.0.1', 9000)
    >>> parse_host_port("9001")
    ('127.0.0.1', 9001)
    """
    s = text.strip()
    if s.startswith("["):
        raise SurgpathInputError(f"IPv6 addresses are not supported, got {text!r}")
    host, sep, port_s = s.rpartition(":")
    if not sep:
        host, port_s = default_host, s
    if not host or not port_s or ":" in host:
        raise SurgpathInputError(f"expected HOST:PORT (e.g. 127.0.0.1:9000), got {text!r}")
    try:
        port = int(port_s)
    except ValueError:
        raise SurgpathInputError(f"port must be an integer, got {port_s!r} in {text!r}") from None
    if not ((0 if allow_zero else 1) <= port <= 65535):
        raise SurgpathInputError(f"port must be in 1..65535, got {port} in {text!r}")
    try:
        info = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError) as err:
        raise SurgpathInputError(f"unknown host {host!r} in {text!r} ({err})") from None
    return str(info[0][4][0]), port


@runtime_checkable
class Sink(Protocol):
    """A destination of serialised messages (see the module notes)."""

    name: str
    closed: bool

    def send(self, line: str) -> None:
        """Queue or send one message (a JSON text, no newline); never blocks.

        Parameters
        ----------
        line : str
            The serialised message, without a trailing newline.
        """

    def poll(self) -> None:
        """Housekeeping while the stream is idle (accept clients, flush backlogs)."""

    def close(self) -> None:
        """Deliver what is pending (bounded time) and release the resource."""

    def stats(self) -> dict[str, Any]:
        """Counts: ``sent``, ``dropped`` and sink-specific ones.

        Returns
        -------
        dict
            At least ``sent`` and ``dropped`` (int); JSON-ready.
        """


class MemorySink:
    """Keeps the messages in a list (for tests and for embedding the stream)."""

    def __init__(self, name: str = "memory") -> None:
        self.name = name
        self.closed = False
        self.lines: list[str] = []

    def send(self, line: str) -> None:
        """Append ``line``.

        Parameters
        ----------
        line : str
            The serialised message, kept as given in :attr:`lines`.
        """
        self.lines.append(line)

    def poll(self) -> None:
        """Nothing to do."""

    def close(self) -> None:
        """Mark closed."""
        self.closed = True

    def stats(self) -> dict[str, Any]:
        """``sent``, ``dropped`` (always 0).

        Returns
        -------
        dict
            ``sent``: the number of lines held; ``dropped``: 0.
        """
        return {"sent": len(self.lines), "dropped": 0}


def _posix_fd(stream: Any) -> int | None:
    """The file descriptor under ``stream`` (POSIX only), or None (a StringIO, capture)."""
    if os.name != "posix":
        return None
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):  # io.UnsupportedOperation is both
        return None
    return fd if isinstance(fd, int) and fd >= 0 else None


class TextStreamSink:
    """JSON lines on a text stream (stdout) through a writer thread and a bounded queue.

    Parameters
    ----------
    stream : TextIO
        Where lines go (``sys.stdout``). With a file descriptor (POSIX) the lines are written
        to it directly with ``select`` and ``os.write`` (at most ``select.PIPE_BUF`` bytes a
        call, so a write never blocks on a full pipe); otherwise (a ``StringIO``) through
        ``stream.write``, flushed after each batch.
    name : str
    max_queue : int
        Messages held for a slow reader before new ones are dropped.
    note : callable
        One-line notes (a broken pipe, drops starting, messages unsent at close).
    close_timeout : float
        Seconds :meth:`close` gives the writer for what is still queued.

    Notes
    -----
    Counts: every :meth:`send` is one message, and once closed ``sent + dropped + unsent``
    equals their number: ``sent`` lines were written whole, ``dropped`` ones never queued
    (full queue, or the reader went away), ``unsent`` ones were queued but not written within
    ``close_timeout`` (a stalled reader; a line being written then may be cut short).
    """

    def __init__(
        self,
        stream: TextIO,
        name: str = "stdout",
        max_queue: int = 65536,
        note: Note = stderr_note,
        close_timeout: float = 2.0,
    ) -> None:
        self.name = name
        self.stream = stream
        self.closed = False
        self.note = note
        self.max_queue = int(max_queue)
        self.close_timeout = float(close_timeout)
        self.messages = 0
        self.sent = 0
        self.dropped = 0
        self.unsent = 0
        self._gone = False
        self._final: dict[str, Any] | None = None
        self._stop = threading.Event()
        self._deadline = math.inf
        self._q: queue.Queue[str] = queue.Queue(maxsize=max_queue)
        self._fd = _posix_fd(stream)
        if self._fd is not None:
            with contextlib.suppress(OSError, ValueError):
                stream.flush()  # whatever was printed before goes first
        self._thread = threading.Thread(target=self._run, name=f"sink-{name}", daemon=True)
        self._thread.start()

    def _take(self, block: bool) -> list[str]:
        batch: list[str] = []
        with contextlib.suppress(queue.Empty):
            batch.append(self._q.get(timeout=0.05) if block else self._q.get_nowait())
            while len(batch) < 1024:
                batch.append(self._q.get_nowait())
        return batch

    def _finished(self) -> bool:
        return time.monotonic() >= self._deadline or (self._stop.is_set() and self._q.empty())

    def _run(self) -> None:
        try:
            if self._fd is None:
                self._write_text()
            else:
                self._write_fd(self._fd)
        except (OSError, ValueError) as err:  # BrokenPipeError, a closed stream
            self.note(f"{self.name} consumer went away ({type(err).__name__}); stopped it")
            self._gone = True
            self.closed = True

    def _write_text(self) -> None:
        while True:
            batch = self._take(block=True)
            if batch:
                self.stream.write("".join(f"{x}\n" for x in batch))
                self.stream.flush()
                self.sent += len(batch)
            if self._finished():
                return

    def _write_fd(self, fd: int) -> None:
        buf = bytearray()
        ends: deque[int] = deque()  # end offset of each line in the bytes queued so far
        queued = written = 0
        while True:
            if time.monotonic() >= self._deadline:
                return
            if len(buf) < select.PIPE_BUF:
                for line in self._take(block=not buf):
                    data = f"{line}\n".encode()
                    buf += data
                    queued += len(data)
                    ends.append(queued)
                if not buf:
                    if self._finished():
                        return
                    continue
            if not select.select([], [fd], [], 0.05)[1]:
                continue
            n = os.write(fd, memoryview(buf)[: select.PIPE_BUF])
            del buf[:n]
            written += n
            while ends and ends[0] <= written:
                ends.popleft()
                self.sent += 1

    def send(self, line: str) -> None:
        """Queue ``line``; a full queue drops it (counted; a note at the first drop).

        Parameters
        ----------
        line : str
            The serialised message; the writer thread adds the newline. Dropped (counted)
            if the sink is closed or the queue is full.
        """
        self.messages += 1
        if self.closed:
            self.dropped += 1
            return
        try:
            self._q.put_nowait(line)
        except queue.Full:
            self.dropped += 1
            if self.dropped == 1:  # once: the summary counts them all
                self.note(
                    f"{self.name} reader is too slow ({self.max_queue} messages waiting): "
                    "dropping new messages whenever the queue is full (counted in the summary)"
                )

    def poll(self) -> None:
        """Nothing to do (the writer thread drains the queue)."""

    def close(self, timeout: float | None = None) -> None:
        """Write what is queued within ``timeout`` seconds, then stop; count what is left.

        Parameters
        ----------
        timeout : float, optional
            Seconds the writer gets at most (default :attr:`close_timeout`); messages still
            queued then are counted ``unsent`` (with a note).
        """
        if self._final is not None:
            return
        wait = self.close_timeout if timeout is None else float(timeout)
        self._deadline = time.monotonic() + wait
        self._stop.set()
        self._thread.join(wait + 0.5)
        self.closed = True
        self.unsent = self.messages - self.sent - self.dropped
        self._final = {"sent": self.sent, "dropped": self.dropped, "unsent": self.unsent}
        if self.unsent and not self._gone:
            self.note(
                f"{self.name}: {self.unsent} messages still queued were not written (the "
                f"reader took none for {wait:g} s at the end); counted unsent"
            )

    def stats(self) -> dict[str, Any]:
        """``messages``, ``sent``, ``dropped``, ``unsent``.

        Returns
        -------
        dict
            ``messages``: lines offered; ``sent``: lines written to the stream;
            ``dropped``: lines not queued (full queue or closed sink); ``unsent``: lines
            queued but not written by the end of :meth:`close` (0 before). Once closed,
            ``sent + dropped + unsent == messages``.
        """
        counts = self._final or {"sent": self.sent, "dropped": self.dropped, "unsent": 0}
        return {"messages": self.messages, **counts}


class FileSink:
    """JSON lines into a file, written atomically (renamed into place on :meth:`close`).

    The temporary file and its rename are :func:`surgpath.io_utils.atomic_open`'s (fsync,
    the usual file mode ``0666 & ~umask``).

    Parameters
    ----------
    path : str or Path
        Destination (``.jsonl``); its folder is created.
    """

    def __init__(self, path: str | Path, name: str | None = None) -> None:
        self.path = Path(path)
        self.name = name or f"file {self.path}"
        self.closed = False
        self.sent = 0
        self._cm = atomic_open(self.path, "w")
        try:
            self._fh = self._cm.__enter__()
        except OSError as err:
            raise SurgpathInputError(f"cannot write here: {err.strerror}", path=path) from None

    def send(self, line: str) -> None:
        """Write ``line`` and a newline (buffered).

        Parameters
        ----------
        line : str
            The serialised message; ignored once the sink is closed.
        """
        if not self.closed:
            self._fh.write(line + "\n")
            self.sent += 1

    def poll(self) -> None:
        """Nothing to do."""

    def close(self) -> None:
        """Flush, fsync and rename the file into place.

        Raises
        ------
        SurgpathInputError
            The file could not be put in place (e.g. a folder of that name appeared); the
            temporary file is removed, so nothing is left half-written.
        """
        if self.closed:
            return
        self.closed = True
        try:
            self._cm.__exit__(None, None, None)
        except OSError as err:
            raise SurgpathInputError(
                f"the stream's file could not be written: {err.strerror}", path=self.path
            ) from None

    def abort(self) -> None:
        """Close without delivering: the temporary file is removed, the destination untouched.

        For a stream that failed (bad input) or never started: a failed run leaves no
        half-written file and an existing one as it was.
        """
        if self.closed:
            return
        self.closed = True
        with contextlib.suppress(OSError, _Aborted):
            self._cm.__exit__(_Aborted, _Aborted(), None)

    def stats(self) -> dict[str, Any]:
        """``sent``, ``dropped`` (0), ``path``.

        Returns
        -------
        dict
            ``sent``: lines written; ``dropped``: 0; ``path``: the destination, as a string.
        """
        return {"sent": self.sent, "dropped": 0, "path": str(self.path)}


STREAM_SUMMARY_FORMAT = "surgpath-stream-summary"
"""The ``format`` of the summary ``surgpath stream --out X.jsonl`` writes beside it (``X.json``)."""

# the keys of a summary written before it had a format (accepted as an earlier summary)
_OLD_SUMMARY_KEYS = ("samples", "messages", "stop_reason", "latency_ms", "sinks", "parameters")


def stream_summary_path(path: str | os.PathLike[str]) -> Path:
    """Where the summary of a stream written to ``path`` goes: ``<stem>.json`` beside it.

    Parameters
    ----------
    path : str or PathLike
        The stream's ``.jsonl`` file.

    Returns
    -------
    Path
        ``path`` with the suffix ``.json``.
    """
    return Path(path).with_suffix(".json")


def earlier_stream_summary(path: Path) -> str:
    """Why ``path`` is not the summary of an earlier stream (``""``: it is one).

    Parameters
    ----------
    path : Path
        An existing file.

    Returns
    -------
    str
        ``""`` for a JSON object of format :data:`STREAM_SUMMARY_FORMAT`, or one without a
        format that has a summary's keys (written before summaries had one); else why not,
        in words whose subject is the file.
    """
    from surgpath.output_files import earlier_marked_json

    return earlier_marked_json(
        STREAM_SUMMARY_FORMAT, "a stream summary", legacy_keys=_OLD_SUMMARY_KEYS
    )(path)


def earlier_stream_log(path: Path) -> str:
    """Why ``path`` is not the messages file of an earlier stream (``""``: it is one).

    Parameters
    ----------
    path : Path
        An existing file.

    Returns
    -------
    str
        ``""`` for a file whose first line is a stream message (a JSON object with ``v``
        and ``kind`` ``"sample"`` or ``"haptic"``), or an empty file beside an earlier
        stream summary (a stream of no samples); else why not, in words whose subject is
        the file.
    """
    import json

    if not path.is_file() or path.is_symlink():
        return "is not a plain file"
    try:
        with open(path, "rb") as fh:
            first = fh.readline(1 << 16)
    except OSError as err:
        return f"cannot be read ({err.strerror or err})"
    if not first.strip():
        summary = stream_summary_path(path)
        if summary.exists() and not earlier_stream_summary(summary):
            return ""
        return "is empty, without a stream summary beside it"
    try:
        msg = json.loads(first)
    except (ValueError, RecursionError):  # not UTF-8, not JSON, too many digits, too deep
        return "starts with a line that is not JSON"
    if not (isinstance(msg, dict) and "v" in msg and msg.get("kind") in ("sample", "haptic")):
        return "starts with a line that is not a stream message"
    return ""


def check_stream_outputs(
    path: str | os.PathLike[str],
    inputs: Sequence[tuple[str | os.PathLike[str], str]] = (),
    flag: str = "--out",
) -> tuple[Path, Path]:
    """Refuse, before a stream starts, a messages file or summary that would replace another.

    Both files (``X.jsonl`` and its summary ``X.json``) go through
    :func:`surgpath.output_files.check_output_file`: a ``.jsonl`` or ``.ndjson`` name, not
    an input (a trial, its sidecar), not a trial a dataset lists, and an existing file only
    when it is an earlier stream's (:func:`earlier_stream_log`,
    :func:`earlier_stream_summary`).

    Parameters
    ----------
    path : str or PathLike
        The messages file (``--out``).
    inputs : sequence of (path, str)
        The stream's input files and what each is (``"the novice trajectory"``).
    flag : str
        The option that named the file, for the messages.

    Returns
    -------
    (Path, Path)
        The messages file and the summary's path.

    Raises
    ------
    SurgpathInputError
        An empty name, another suffix, or either file would replace what is not an earlier
        stream's output (one line naming the file).
    """
    from surgpath.output_files import check_output_file

    if not str(path).strip():
        raise SurgpathInputError(f"{flag} is empty; give a .jsonl file to write")
    log = check_output_file(
        path,
        "stream log",
        inputs=inputs,
        earlier=earlier_stream_log,
        suffixes=(".jsonl", ".ndjson"),
        flag=flag,
    )
    summary = check_output_file(
        stream_summary_path(log),
        "stream summary",
        inputs=inputs,
        earlier=earlier_stream_summary,
        flag=flag,
    )
    return log, summary


class _Aborted(Exception):
    """Thrown into :func:`atomic_open` to discard a :class:`FileSink`'s temporary file."""


class UdpSink:
    """One UDP datagram per message to ``host:port``, fire-and-forget.

    Parameters
    ----------
    host : str
        Receiver address (default loopback).
    port : int
        Receiver port.
    note : callable
        One-line note, once, when a message over :attr:`MAX_DATAGRAM` bytes is dropped.
    """

    MAX_DATAGRAM = 65000

    def __init__(
        self,
        host: str = LOOPBACK,
        port: int = 0,
        name: str | None = None,
        note: Note = stderr_note,
    ) -> None:
        self.address = (host, int(port))
        self.note = note
        self.oversize = 0
        self.name = name or f"udp {host}:{port}"
        self.closed = False
        self.sent = 0
        self.dropped = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)

    def send(self, line: str) -> None:
        """Send one datagram; a full buffer, an error or an oversize message counts a drop.

        Parameters
        ----------
        line : str
            The serialised message, sent UTF-8 encoded without a newline; dropped (counted)
            if the sink is closed or it exceeds :attr:`MAX_DATAGRAM` bytes.
        """
        data = line.encode("utf-8")
        if self.closed or len(data) > self.MAX_DATAGRAM:
            self.dropped += 1
            if not self.closed:
                self.oversize += 1
                if self.oversize == 1:
                    self.note(
                        f"{self.name}: a message of {len(data)} bytes is over the "
                        f"{self.MAX_DATAGRAM}-byte datagram limit; such messages are dropped "
                        "(counted; fewer look-ahead points make them smaller)"
                    )
            return
        try:
            self._sock.sendto(data, self.address)
            self.sent += 1
        except OSError:  # EAGAIN / ENOBUFS / ECONNREFUSED: never wait, never stop
            self.dropped += 1

    def poll(self) -> None:
        """Nothing to do."""

    def close(self) -> None:
        """Close the socket."""
        self.closed = True
        self._sock.close()

    def stats(self) -> dict[str, Any]:
        """``sent``, ``dropped``.

        Returns
        -------
        dict
            ``sent``: datagrams handed to the socket; ``dropped``: messages not sent.
        """
        return {"sent": self.sent, "dropped": self.dropped}


def _unacknowledged(sock: socket.socket) -> int:
    """Bytes in ``sock``'s kernel send queue not yet acknowledged by the peer (Linux), or 0."""
    try:
        import fcntl
        import termios

        raw = fcntl.ioctl(sock.fileno(), termios.TIOCOUTQ, b"\0\0\0\0")  # = SIOCOUTQ
    except (ImportError, AttributeError, OSError):
        return 0
    return max(0, int(struct.unpack("i", raw)[0]))


class _Client:
    def __init__(self, sock: socket.socket, peer: str) -> None:
        self.sock = sock
        self.peer = peer
        self.backlog = bytearray()
        self.sent = 0
        self.queued = 0  # bytes ever queued for this client
        self.written = 0  # bytes the kernel took (send() returned)
        # (end offset, time queued) of each message the peer has not acknowledged yet
        self.marks: deque[tuple[int, float]] = deque()

    def add(self, data: bytes, now: float) -> None:
        self.backlog += data
        self.queued += len(data)
        self.marks.append((self.queued, now))

    def lag(self, now: float) -> float:
        """Seconds the oldest message not yet acknowledged by the peer has waited."""
        delivered = self.written - _unacknowledged(self.sock)
        while self.marks and self.marks[0][0] <= delivered:
            self.marks.popleft()
        return now - self.marks[0][1] if self.marks else 0.0


class TcpServerSink:
    """A TCP server that streams every message, as a JSON line, to all connected clients.

    Parameters
    ----------
    host : str
        Address to listen on (default loopback: only this machine can connect).
    port : int
        Port; 0 picks a free one (see :attr:`address`).
    max_backlog : int
        Bytes a client may have pending before it is dropped as too slow.
    note : callable
        One-line notes (client connected, dropped, disconnected).
    max_lag : float
        Seconds a message may wait for a client (in the server's backlog, or in the kernel's
        send queue unacknowledged by the client, Linux) before the client is dropped as too
        slow. Default 1 s: 30 samples at 30 Hz, far more than a client that keeps up ever
        lags (a few ms; a descheduled reader on a loaded machine, a few hundred ms), and
        short enough that a display never shows a suggestion seconds old.
    send_buffer : int
        ``SO_SNDBUF`` of each client socket (bytes; the kernel may double it): fixed, so that
        the kernel's send-buffer autotuning (up to megabytes) does not hide a slow client
        where its queue cannot be measured.

    Notes
    -----
    Single-threaded and non-blocking: new clients are accepted, and backlogs flushed, on each
    :meth:`send` and :meth:`poll`. A client receives the messages sent after it connected.
    What a client's own socket has received but its program not read yet (its receive
    buffer, typically 64-200 kB) is out of the server's sight: it adds to the lag bound.
    """

    def __init__(
        self,
        host: str = LOOPBACK,
        port: int = 0,
        max_backlog: int = 1 << 20,
        note: Note = stderr_note,
        name: str | None = None,
        max_lag: float = 1.0,
        send_buffer: int = 1 << 16,
    ) -> None:
        if not (math.isfinite(max_lag) and max_lag > 0):
            raise SurgpathInputError(f"the tcp clients' max lag must be positive, got {max_lag}")
        self.note = note
        self.max_backlog = int(max_backlog)
        self.max_lag = float(max_lag)
        self.send_buffer = int(send_buffer)
        self.closed = False
        self.clients: list[_Client] = []
        self.sent = 0
        self.dropped_clients: list[dict[str, str]] = []
        self.n_connected = 0
        self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._server.bind((host, int(port)))
        except OSError as err:
            self._server.close()
            raise SurgpathInputError(
                f"cannot listen on {host}:{port} ({err.strerror or err})"
            ) from None
        self._server.listen(16)
        self._server.setblocking(False)
        self.address: tuple[str, int] = self._server.getsockname()[:2]
        self.name = name or f"tcp {self.address[0]}:{self.address[1]}"

    def _accept(self) -> None:
        while True:
            try:
                sock, peer = self._server.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.send_buffer)
            self.clients.append(_Client(sock, f"{peer[0]}:{peer[1]}"))
            self.n_connected += 1
            self.note(f"tcp client {peer[0]}:{peer[1]} connected")

    def wait_for_clients(self, n: int, timeout: float | None = None) -> int:
        """Block until ``n`` clients are connected (or ``timeout`` seconds); return the count.

        Parameters
        ----------
        n : int
            Number of connected clients to wait for.
        timeout : float, optional
            Seconds to wait at most; None waits indefinitely.

        Returns
        -------
        int
            The number of clients connected when it returns (less than ``n`` on timeout).

        Raises
        ------
        SurgpathInputError
            ``n`` is negative.
        """
        if n < 0:
            raise SurgpathInputError(f"the number of tcp clients to wait for is negative: {n}")
        deadline = None if timeout is None else time.monotonic() + timeout
        with selectors.DefaultSelector() as sel:
            sel.register(self._server, selectors.EVENT_READ)
            while len(self.clients) < n:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    break
                if sel.select(timeout=left if left is not None else 0.5):
                    self._accept()
        return len(self.clients)

    def _drop(self, client: _Client, why: str, reset: bool = False) -> None:
        with contextlib.suppress(ValueError):
            self.clients.remove(client)
        if reset:  # discard what the kernel still holds for it (a plain close would send it)
            with contextlib.suppress(OSError):
                client.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        with contextlib.suppress(OSError):
            client.sock.close()
        self.dropped_clients.append({"client": client.peer, "reason": why})
        self.note(f"tcp client {client.peer} {why}")

    def _flush(self, client: _Client) -> None:
        while client.backlog:
            try:
                n = client.sock.send(client.backlog)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as err:
                self._drop(client, f"disconnected ({type(err).__name__}); dropped")
                return
            del client.backlog[:n]
            client.written += n

    def _check_lag(self, client: _Client, now: float) -> bool:
        """Drop ``client`` if a message has waited too long for it; True if it stays."""
        if client not in self.clients:
            return False
        if len(client.backlog) > self.max_backlog:
            self._drop(
                client,
                f"fell behind ({len(client.backlog)} bytes pending); dropped as too slow",
                reset=True,
            )
            return False
        lag = client.lag(now)
        if lag > self.max_lag:
            self._drop(
                client,
                f"fell behind (a message waited {lag:.2f} s, over the {self.max_lag:g} s "
                f"limit; {len(client.backlog) + _unacknowledged(client.sock)} bytes pending); "
                "dropped as too slow",
                reset=True,
            )
            return False
        return True

    def send(self, line: str) -> None:
        """Append ``line`` to every client's backlog and send what the sockets take now.

        New clients are accepted first; a client whose backlog then exceeds
        :attr:`max_backlog` bytes, or for whom a message has waited over :attr:`max_lag`
        seconds, is dropped as too slow.

        Parameters
        ----------
        line : str
            The serialised message; a newline is added. Ignored once the sink is closed.
        """
        if self.closed:
            return
        self._accept()
        data = (line + "\n").encode("utf-8")
        now = time.monotonic()
        for c in list(self.clients):
            c.add(data, now)
            self._flush(c)
            if self._check_lag(c, now):
                c.sent += 1
        self.sent += 1

    def poll(self) -> None:
        """Accept new clients, flush backlogs, drop clients too far behind."""
        if self.closed:
            return
        self._accept()
        now = time.monotonic()
        for c in list(self.clients):
            self._flush(c)
            self._check_lag(c, now)

    def close(self, timeout: float = 2.0) -> None:
        """Flush backlogs for at most ``timeout`` seconds, then close every connection.

        Parameters
        ----------
        timeout : float
            Seconds to keep flushing pending backlogs before closing.
        """
        if self.closed:
            return
        deadline = time.monotonic() + timeout
        while any(c.backlog for c in self.clients) and time.monotonic() < deadline:
            for c in list(self.clients):
                self._flush(c)
            time.sleep(0.002)
        for c in list(self.clients):
            with contextlib.suppress(OSError):
                c.sock.shutdown(socket.SHUT_RDWR)
            with contextlib.suppress(OSError):
                c.sock.close()
        self.clients.clear()
        self._server.close()
        self.closed = True

    def stats(self) -> dict[str, Any]:
        """``sent`` (messages offered), ``clients_connected``, ``clients_dropped``.

        Returns
        -------
        dict
            ``sent``: messages offered; ``dropped``: 0; ``address``: ``"host:port"``;
            ``clients_connected``: clients ever accepted; ``clients_dropped``: a list of
            ``{"client", "reason"}`` dicts.
        """
        return {
            "sent": self.sent,
            "dropped": 0,
            "address": f"{self.address[0]}:{self.address[1]}",
            "clients_connected": self.n_connected,
            "clients_dropped": self.dropped_clients,
        }
