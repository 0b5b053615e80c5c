"""Sinks on real loopback sockets (ephemeral ports): UDP, the TCP server, files, stdout."""

from __future__ import annotations

import contextlib
import io
import json
import os
import socket
import stat
import threading
import time

import pytest

from surgpath.errors import SurgpathInputError
from surgpath.feedback.sinks import (
    FileSink,
    TcpServerSink,
    TextStreamSink,
    UdpSink,
    parse_host_port,
)

TIMEOUT = 5.0


def _udp_receiver() -> socket.socket:
    r = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    r.bind(("127.0.0.1", 0))
    r.settimeout(TIMEOUT)
    return r


def _read_lines(sock: socket.socket, n: int | None = None) -> list[str]:
    """Read JSON lines until EOF (or ``n`` lines)."""
    sock.settimeout(TIMEOUT)
    buf = b""
    while n is None or buf.count(b"\n") < n:
        chunk = sock.recv(65536)
        if not chunk:
            break
        buf += chunk
    return buf.decode().splitlines()


@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("127.0.0.1:9000", ("127.0.0.1", 9000)),
        ("9001", ("127.0.0.1", 9001)),
        ("localhost:9002", ("127.0.0.1", 9002)),
    ],
)
def test_parse_host_port(text, want):
    assert parse_host_port(text) == want


@pytest.mark.parametrize(
    "text",
    [
        "127.0.0.1:",
        "127.0.0.1:abc",
        "1.2.3.4:70000",
        ":9000",
        "[::1]:9000",
        "a:b:9000",
        "no such host!:9000",
        "0",
    ],
)
def test_parse_host_port_rejects_bad_addresses(text):
    with pytest.raises(SurgpathInputError):
        parse_host_port(text)


def test_parse_host_port_allows_port_zero_for_servers():
    assert parse_host_port("0", allow_zero=True) == ("127.0.0.1", 0)


def test_udp_sink_sends_one_datagram_per_message():
    r = _udp_receiver()
    sink = UdpSink("127.0.0.1", r.getsockname()[1])
    lines = [f'{{"i":{i}}}' for i in range(20)]
    for line in lines:
        sink.send(line)
    got = [r.recv(65536).decode() for _ in lines]
    sink.close()
    r.close()
    assert got == lines
    assert sink.stats() == {"sent": 20, "dropped": 0}


def test_udp_sink_without_a_receiver_never_raises():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # nobody listens there now
    sink = UdpSink("127.0.0.1", port)
    for i in range(50):
        sink.send(f'{{"i":{i}}}')
    sink.close()
    s = sink.stats()
    assert s["sent"] + s["dropped"] == 50


def test_tcp_server_serves_every_client_and_survives_a_disconnect():
    notes: list[str] = []
    srv = TcpServerSink("127.0.0.1", 0, note=notes.append)
    host, port = srv.address
    assert host == "127.0.0.1" and port > 0
    a = socket.create_connection((host, port), timeout=TIMEOUT)
    b = socket.create_connection((host, port), timeout=TIMEOUT)
    assert srv.wait_for_clients(2, timeout=TIMEOUT) == 2
    lines = [f'{{"i":{i}}}' for i in range(200)]
    for line in lines[:10]:
        srv.send(line)
    assert _read_lines(a, 10) == lines[:10]
    a.close()  # a display goes away mid-stream
    for line in lines[10:]:
        srv.send(line)
        time.sleep(0.0005)
    srv.close()
    assert _read_lines(b) == lines  # the other client got everything, then EOF
    b.close()
    assert any("disconnected" in n for n in notes)
    assert len(srv.stats()["clients_dropped"]) == 1


def test_tcp_client_that_does_not_read_is_dropped_without_blocking():
    notes: list[str] = []
    srv = TcpServerSink("127.0.0.1", 0, max_backlog=4096, note=notes.append)
    slow = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    slow.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    slow.connect(srv.address)
    fast = socket.create_connection(srv.address, timeout=TIMEOUT)
    srv.wait_for_clients(2, timeout=TIMEOUT)
    srv.clients[0].sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
    line = '{"pad":"' + "x" * 400 + '"}'
    got: list[str] = []
    fast.setblocking(False)
    for _ in range(3000):  # ~1.2 MB: far more than the slow client's buffers take
        srv.send(line)
        try:
            got.extend(fast.recv(1 << 20).decode().splitlines(keepends=True))
        except BlockingIOError:
            pass
    srv.close()
    fast.setblocking(True)
    fast.settimeout(TIMEOUT)
    rest = b""
    while chunk := fast.recv(1 << 20):
        rest += chunk
    text = "".join(got) + rest.decode()
    assert text.count("\n") == 3000  # the reading client lost nothing
    assert any("fell behind" in n for n in notes)
    assert srv.stats()["clients_dropped"][0]["reason"].startswith("fell behind")
    slow.close()
    fast.close()


def test_tcp_server_rejects_a_port_in_use():
    srv = TcpServerSink("127.0.0.1", 0)
    try:
        with pytest.raises(SurgpathInputError, match="cannot listen"):
            TcpServerSink("127.0.0.1", srv.address[1])
    finally:
        srv.close()


def test_file_sink_appears_only_when_closed(tmp_path):
    path = tmp_path / "sub" / "s.jsonl"
    sink = FileSink(path)
    sink.send('{"i":0}')
    sink.send('{"i":1}')
    assert not path.exists()
    sink.close()
    assert path.read_text().splitlines() == ['{"i":0}', '{"i":1}']
    assert list(path.parent.iterdir()) == [path]


class _BrokenStream(io.StringIO):
    def write(self, s: str) -> int:
        raise BrokenPipeError


def test_text_sink_writes_in_order_and_notes_a_broken_pipe():
    out = io.StringIO()
    sink = TextStreamSink(out)
    for i in range(500):
        sink.send(f'{{"i":{i}}}')
    sink.close()
    assert out.getvalue().splitlines() == [f'{{"i":{i}}}' for i in range(500)]
    notes: list[str] = []
    broken = TextStreamSink(_BrokenStream(), note=notes.append)
    broken.send("{}")
    broken.close()
    assert broken.closed and notes and "went away" in notes[0]


def test_file_sink_that_cannot_be_put_in_place_says_so_and_leaves_nothing(tmp_path):
    path = tmp_path / "s.jsonl"
    sink = FileSink(path)
    sink.send('{"i":0}')
    path.mkdir()  # something took the name while the stream ran
    with pytest.raises(SurgpathInputError, match="could not be written"):
        sink.close()
    assert path.is_dir() and list(path.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.jsonl"]  # no temporary left


def test_tcp_client_that_reads_too_slowly_is_dropped_once_a_message_waited_max_lag():
    """A client that reads, but far slower than the stream, is dropped within the lag bound.

    Oracle: each message carries the time it was sent; the drop comes before the stream's
    end (in its first half), well before the 1 MiB backlog bound would be reached, and the
    slow client got only the beginning of the stream."""
    notes: list[str] = []
    srv = TcpServerSink("127.0.0.1", 0, note=notes.append, max_lag=0.3)
    slow = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    slow.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8192)
    slow.connect(srv.address)
    fast = socket.create_connection(srv.address, timeout=TIMEOUT)
    assert srv.wait_for_clients(2, timeout=TIMEOUT) == 2
    slow_got, fast_got = bytearray(), bytearray()

    def read(sock: socket.socket, into: bytearray, chunk: int, pause: float) -> None:
        sock.settimeout(TIMEOUT)
        with contextlib.suppress(OSError):
            while data := sock.recv(chunk):
                into.extend(data)
                time.sleep(pause)

    readers = [
        threading.Thread(target=read, args=(slow, slow_got, 512, 0.05)),  # ~10 kB/s
        threading.Thread(target=read, args=(fast, fast_got, 1 << 16, 0.0)),
    ]
    for r in readers:
        r.start()
    n, pad, t0 = 600, "x" * 800, time.monotonic()
    dropped_at = None
    for i in range(n):  # ~0.5 MB over ~1.2 s: ~400 kB/s
        srv.send(json.dumps({"i": i, "ts": time.monotonic() - t0, "pad": pad}))
        if dropped_at is None and srv.stats()["clients_dropped"]:
            dropped_at = i
        time.sleep(0.002)
    srv.close()
    for r in readers:
        r.join(TIMEOUT)
    slow.close()
    fast.close()
    assert fast_got.count(b"\n") == n  # the client that keeps up lost nothing
    reason = srv.stats()["clients_dropped"][0]["reason"]
    assert "waited" in reason and "over the 0.3 s limit" in reason, reason
    assert any("fell behind" in x for x in notes)
    assert dropped_at is not None and dropped_at < n / 2  # within ~0.6 s of the stream
    assert slow_got.count(b"\n") < n / 4  # it never got the stream's later part


def test_tcp_client_that_keeps_up_is_not_dropped_by_the_lag_bound():
    srv = TcpServerSink("127.0.0.1", 0, note=lambda m: None, max_lag=0.3)
    c = socket.create_connection(srv.address, timeout=TIMEOUT)
    srv.wait_for_clients(1, timeout=TIMEOUT)
    c.setblocking(False)
    got = b""
    for i in range(400):
        srv.send(f'{{"i":{i},"pad":"{"x" * 800}"}}')
        with contextlib.suppress(BlockingIOError):
            got += c.recv(1 << 20)
        time.sleep(0.002)
    srv.close()
    c.setblocking(True)
    c.settimeout(TIMEOUT)
    while chunk := c.recv(1 << 20):
        got += chunk
    c.close()
    assert got.count(b"\n") == 400 and srv.stats()["clients_dropped"] == []


def test_tcp_server_rejects_a_bad_max_lag():
    with pytest.raises(SurgpathInputError, match="max lag"):
        TcpServerSink("127.0.0.1", 0, max_lag=0.0)


def test_text_sink_on_a_stalled_pipe_notes_drops_counts_add_up_and_closes_promptly():
    """Nobody reads the pipe: a note when drops start, a bounded close, and every message
    counted once: ``sent`` (= the complete lines in the pipe) + ``dropped`` + ``unsent``."""
    r, w = os.pipe()
    stream = open(w, "w", encoding="utf-8")  # closed below
    notes: list[str] = []
    sink = TextStreamSink(stream, max_queue=100, note=notes.append, close_timeout=0.3)
    n = 2000
    for i in range(n):  # 2000 x ~100 bytes: 3x a 64 kB pipe buffer, 20x the queue
        sink.send(f'{{"i":{i:04d},"pad":"{"x" * 85}"}}')
        time.sleep(0.0002)
    t0 = time.monotonic()
    sink.close()
    took = time.monotonic() - t0
    st = sink.stats()
    os.set_blocking(r, False)
    data = b""
    with contextlib.suppress(BlockingIOError):
        while chunk := os.read(r, 1 << 16):
            data += chunk
    os.close(r)
    with contextlib.suppress(OSError):
        stream.close()
    assert took < 1.5, took
    assert st["messages"] == n
    assert st["sent"] + st["dropped"] + st["unsent"] == n, st
    assert st["dropped"] > 0 and st["unsent"] > 0 and st["sent"] == data.count(b"\n")
    lines = data.split(b"\n")[: st["sent"]]
    assert [int(x[5:9]) for x in lines] == list(range(st["sent"]))  # in order, none cut
    assert any("too slow" in x for x in notes), notes
    assert any(f"{st['unsent']} messages" in x and "not written" in x for x in notes), notes
    assert sum("too slow" in x for x in notes) == 1  # one note, not one per drop


def test_text_sink_on_a_pipe_that_is_read_delivers_everything():
    r, w = os.pipe()
    stream = open(w, "w", encoding="utf-8")  # closed below
    got = bytearray()

    def read() -> None:
        while chunk := os.read(r, 1 << 16):
            got.extend(chunk)

    th = threading.Thread(target=read)
    th.start()
    sink = TextStreamSink(stream, note=lambda m: None)
    for i in range(5000):
        sink.send(f'{{"i":{i}}}')
    sink.close()
    stream.close()
    th.join(TIMEOUT)
    os.close(r)
    assert got.decode().splitlines() == [f'{{"i":{i}}}' for i in range(5000)]
    assert sink.stats() == {"messages": 5000, "sent": 5000, "dropped": 0, "unsent": 0}


def test_file_sink_has_the_usual_file_mode(tmp_path):
    old = os.umask(0o022)
    try:
        sink = FileSink(tmp_path / "s.jsonl")
        sink.send("{}")
        sink.close()
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "s.jsonl").stat().st_mode) == 0o644


def test_file_sink_abort_leaves_an_existing_file_as_it_was(tmp_path):
    path = tmp_path / "s.jsonl"
    path.write_bytes(b'{"old":1}\n')
    sink = FileSink(path)
    sink.send('{"new":1}')
    sink.abort()
    assert path.read_bytes() == b'{"old":1}\n'
    assert [p.name for p in tmp_path.iterdir()] == ["s.jsonl"]


def test_udp_sink_notes_an_oversize_message_once():
    rx = _udp_receiver()
    notes: list[str] = []
    sink = UdpSink(*rx.getsockname(), note=notes.append)
    big = '"' + "x" * 70000 + '"'
    sink.send(big)
    sink.send(big)
    sink.send("{}")
    sink.close()
    assert json.loads(rx.recv(65536)) == {}
    rx.close()
    assert sink.stats() == {"sent": 1, "dropped": 2}
    assert len(notes) == 1 and "datagram limit" in notes[0]
