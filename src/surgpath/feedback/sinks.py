"""Where stream messages go: JSON lines on stdout or a file, UDP datagrams, a TCP server.

Every sink takes one already-serialised message (a JSON text without the newline) per
:meth:`send` call and **never blocks the streamer**:

- :class:`TextStreamSink` (stdout): a writer thread drains a bounded queue; when the reader
  of the pipe is too slow and the queue is full, messages are dropped and counted.
- :class:`FileSink`: JSON lines written to a temporary file beside the destination, renamed
  onto it when the stream stops (atomic: a reader never sees half a file; for live consumers
  use UDP or TCP); :meth:`FileSink.abort` discards it when the stream fails.
- :class:`UdpSink`: one datagram per message, fire-and-forget (a non-blocking socket; a full
  buffer or an absent receiver counts a drop).
- :class:`TcpServerSink`: a server any number of display clients connect to; each gets every
  message as a JSON line from the moment it connects. Sockets are non-blocking with a bounded
  per-client backlog: a client that falls behind (backlog over ``max_backlog`` bytes) or
  disconnects is dropped with a one-line note, the others go on.

Addresses default to loopback (127.0.0.1); :func:`parse_host_port` reads ``HOST:PORT``.
"""

from __future__ import annotations

import contextlib
import os
import queue
import selectors
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, TextIO, runtime_checkable

from surgpath.errors import SurgpathInputError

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


class TextStreamSink:
    """JSON lines on a text stream (stdout) through a writer thread and a bounded queue.

    Parameters
    ----------
    stream : TextIO
        Where lines go (``sys.stdout``); flushed after each batch.
    name : str
    max_queue : int
        Messages held for a slow reader before new ones are dropped.
    note : callable
        One-line notes (a broken pipe, drops).
    """

    def __init__(
        self,
        stream: TextIO,
        name: str = "stdout",
        max_queue: int = 65536,
        note: Note = stderr_note,
    ) -> None:
        self.name = name
        self.stream = stream
        self.closed = False
        self.note = note
        self.sent = 0
        self.dropped = 0
        self._q: queue.Queue[str | None] = queue.Queue(maxsize=max_queue)
        self._thread = threading.Thread(target=self._write, name=f"sink-{name}", daemon=True)
        self._thread.start()

    def _write(self) -> None:
        while True:
            item = self._q.get()
            batch = [item]
            with contextlib.suppress(queue.Empty):
                while len(batch) < 1024:
                    batch.append(self._q.get_nowait())
            stop = None in batch
            text = "".join(f"{x}\n" for x in batch if x is not None)
            try:
                if text:
                    self.stream.write(text)
                    self.stream.flush()
                    self.sent += text.count("\n")
            except (BrokenPipeError, ValueError, OSError) as err:
                if not self.closed:
                    self.note(f"{self.name} consumer went away ({type(err).__name__}); stopped it")
                self.closed = True
                return
            if stop:
                return

    def send(self, line: str) -> None:
        """Queue ``line``; a full queue drops it (counted).

        Parameters
        ----------
        line : str
            The serialised message; the writer thread adds the newline. Dropped (counted)
            if the sink is closed or the queue is full.
        """
        if self.closed:
            self.dropped += 1
            return
        try:
            self._q.put_nowait(line)
        except queue.Full:
            self.dropped += 1

    def poll(self) -> None:
        """Nothing to do (the writer thread drains the queue)."""

    def close(self, timeout: float = 10.0) -> None:
        """Write what is queued (at most ``timeout`` seconds), then stop the writer.

        Parameters
        ----------
        timeout : float
            Seconds to wait to queue the stop marker, and again for the writer to finish.
        """
        if self._thread.is_alive():
            try:
                self._q.put(None, timeout=timeout)
            except queue.Full:
                pass
            self._thread.join(timeout)
        self.closed = True

    def stats(self) -> dict[str, Any]:
        """``sent``, ``dropped``.

        Returns
        -------
        dict
            ``sent``: lines written to the stream; ``dropped``: lines not queued (full
            queue or closed sink).
        """
        return {"sent": self.sent, "dropped": self.dropped}


class FileSink:
    """JSON lines into a file, written atomically (renamed into place on :meth:`close`).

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
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(
                prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent
            )
        except OSError as err:
            raise SurgpathInputError(f"cannot write here: {err.strerror}", path=path) from None
        self._tmp = Path(tmp)
        self._fh = os.fdopen(fd, "w", encoding="utf-8")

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
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            os.replace(self._tmp, self.path)
        except OSError as err:
            with contextlib.suppress(OSError):
                self._fh.close()
            with contextlib.suppress(OSError):
                self._tmp.unlink()
            raise SurgpathInputError(
                f"the stream's file could not be written: {err.strerror}", path=self.path
            ) from None

    def abort(self) -> None:
        """Close without delivering: the temporary file is removed, the destination untouched.

        For a stream that failed (bad input): a failed run leaves no half-written file.
        """
        if self.closed:
            return
        self.closed = True
        self._fh.close()
        with contextlib.suppress(OSError):
            self._tmp.unlink()

    def stats(self) -> dict[str, Any]:
        """``sent``, ``dropped`` (0), ``path``.

        Returns
        -------
        dict
            ``sent``: lines written; ``dropped``: 0; ``path``: the destination, as a string.
        """
        return {"sent": self.sent, "dropped": 0, "path": str(self.path)}


class UdpSink:
    """One UDP datagram per message to ``host:port``, fire-and-forget.

    Parameters
    ----------
    host : str
        Receiver address (default loopback).
    port : int
        Receiver port.
    """

    MAX_DATAGRAM = 65000

    def __init__(self, host: str = LOOPBACK, port: int = 0, name: str | None = None) -> None:
        self.address = (host, int(port))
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


class _Client:
    def __init__(self, sock: socket.socket, peer: str) -> None:
        self.sock = sock
        self.peer = peer
        self.backlog = bytearray()
        self.sent = 0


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

    Notes
    -----
    Single-threaded and non-blocking: new clients are accepted, and backlogs flushed, on each
    :meth:`send` and :meth:`poll`. A client receives the messages sent after it connected.
    """

    def __init__(
        self,
        host: str = LOOPBACK,
        port: int = 0,
        max_backlog: int = 1 << 20,
        note: Note = stderr_note,
        name: str | None = None,
    ) -> None:
        self.note = note
        self.max_backlog = int(max_backlog)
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
        """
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

    def _drop(self, client: _Client, why: str) -> None:
        with contextlib.suppress(ValueError):
            self.clients.remove(client)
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

    def send(self, line: str) -> None:
        """Append ``line`` to every client's backlog and send what the sockets take now.

        New clients are accepted first; a client whose backlog then exceeds
        :attr:`max_backlog` bytes is dropped as too slow.

        Parameters
        ----------
        line : str
            The serialised message; a newline is added. Ignored once the sink is closed.
        """
        if self.closed:
            return
        self._accept()
        data = (line + "\n").encode("utf-8")
        for c in list(self.clients):
            c.backlog += data
            self._flush(c)
            if c in self.clients:
                if len(c.backlog) > self.max_backlog:
                    self._drop(
                        c, f"fell behind ({len(c.backlog)} bytes pending); dropped as too slow"
                    )
                else:
                    c.sent += 1
        self.sent += 1

    def poll(self) -> None:
        """Accept new clients and flush backlogs."""
        if self.closed:
            return
        self._accept()
        for c in list(self.clients):
            self._flush(c)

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
