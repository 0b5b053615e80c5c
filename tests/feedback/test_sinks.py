"""Sinks on real loopback sockets (ephemeral ports): UDP, the TCP server, files, stdout."""

from __future__ import annotations

import io
import socket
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
