"""``surgpath stream``: sinks agree, the JSON summary, and one-line errors (exit 2)."""

from __future__ import annotations

import io
import json
import re
import socket
import threading
import time

import pytest

from surgpath.cli import main

TIMEOUT = 20.0


def _without_latency(lines: list[str]) -> list[dict]:
    """Messages of one run, minus ``latency_ms`` (the only field that differs between runs)."""
    msgs = [json.loads(x) for x in lines]
    for m in msgs:
        assert m.pop("latency_ms") >= 0
    return msgs


def _same(a, b, tol: float = 0.0) -> bool:
    """Equal structure and values; floats to ``tol`` (default: exactly).

    The stream is reproducible run to run in one process, threads included: the warm
    start's least squares runs in float64 (in float32, MKL's ``lstsq`` differed by 4e-7
    between calls on the same inputs, and the optimiser carried that into every later
    update, 0 to 1.1e-6 in a position)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) and isinstance(b, float):
        return abs(a - b) <= tol * max(1.0, abs(a))
    return a == b


def _base(files) -> list[str]:
    return [
        "stream",
        str(files["model"]),
        "--expert",
        str(files["expert"]),
        "--steps",
        "2",
        "--span",
        "64",
        "--hop",
        "32",
    ]


def test_stdout_tcp_and_file_streams_are_identical(stream_files, tmp_path, capsys):
    base = [*_base(stream_files), "--novice", str(stream_files["novice"])]
    assert main([*base, "--stdout"]) == 0
    out, err = capsys.readouterr()
    stdout_lines = out.splitlines()
    assert len(stdout_lines) == 180 and "latency per sample" in err
    msgs = [json.loads(x) for x in stdout_lines]
    assert [m["index"] for m in msgs] == list(range(180))
    assert sum(m["state"] == "optimised" for m in msgs) == 4

    rc: list[int] = []
    th = threading.Thread(
        target=lambda: rc.append(main([*base, "--tcp", "0", "--wait-clients", "1"]))
    )
    th.start()
    seen, deadline, port = "", time.monotonic() + TIMEOUT, None
    while port is None and time.monotonic() < deadline:
        seen += capsys.readouterr().err
        m = re.search(r"streaming on tcp 127\.0\.0\.1:(\d+)", seen)
        port = int(m.group(1)) if m else None
        time.sleep(0.02)
    assert port, seen
    with socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT) as c:
        buf = b""
        while chunk := c.recv(1 << 16):
            buf += chunk
    th.join(TIMEOUT)
    assert rc == [0]
    assert _same(_without_latency(buf.decode().splitlines()), _without_latency(stdout_lines))

    out_file = tmp_path / "s.jsonl"
    assert main([*base, "--out", str(out_file), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert _same(
        _without_latency(out_file.read_text().splitlines()), _without_latency(stdout_lines)
    )
    assert summary["samples"] == 180 and summary["stop_reason"] == "end of input"
    assert set(summary["latency_ms"]) == {"median", "p95", "max", "mean"}
    assert summary["parameters"]["updates"] == "inline"
    side = json.loads(out_file.with_suffix(".json").read_text())
    assert side["parameters"]["construction"]["steps"] == 2 and "versions" in side


def test_stdin_stream_with_udp(stream_files, monkeypatch, capsys):
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(TIMEOUT)
    lines = "".join(json.dumps({"t": i / 30, "x": 0.01 * i, "y": 1.0}) + "\n" for i in range(20))
    monkeypatch.setattr("sys.stdin", io.StringIO(lines))
    port = rx.getsockname()[1]
    argv = [*_base(stream_files), "--stdin", "--udp", f"127.0.0.1:{port}", "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    got = [json.loads(rx.recv(65536)) for _ in range(20)]
    rx.close()
    assert [m["index"] for m in got] == list(range(20))
    assert got[5]["trainee"] == {"x": 0.05, "y": 1.0}
    assert summary["samples"] == 20 and summary["parameters"]["updates"] == "background"


@pytest.mark.parametrize(
    ("extra", "stdin", "match"),
    [
        (["--stdin"], '{"t": 0, "x": 1, "y": 2}\n{"t": 0.1, "x": 1\n', "<stdin>, line 2"),
        (["--stdin", "--udp", "localhost"], "", "port must be an integer"),
        (["--stdin", "--udp", "nohost:ab:12"], "", "HOST:PORT"),
        (["--stdin", "--tcp", "127.0.0.1:99999"], "", "1..65535"),
        (["--stdin", "--json"], "", "--json prints the summary"),
        (["--stdin", "--haptic-rate", "500", "--lookahead", "0", "--udp", "9"], "", "look-ahead"),
    ],
)
def test_bad_input_is_one_line_exit_2(stream_files, monkeypatch, capsys, extra, stdin, match):
    monkeypatch.setattr("sys.stdin", io.StringIO(stdin))
    assert main([*_base(stream_files), *extra]) == 2
    _out, err = capsys.readouterr()
    assert match in err and err.count("\n") == 1 and err.startswith("surgpath: error:")


def test_model_expert_channel_mismatch_is_exit_2(stream_files, capsys):
    argv = [
        "stream",
        str(stream_files["model"]),
        "--expert",
        str(stream_files["expert_xz"]),
        "--novice",
        str(stream_files["novice"]),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "lacks channels ['y']" in err and err.count("\n") == 1


def test_stream_help_documents_every_message_key():
    from surgpath.cli.stream_cmds import STREAM_EPILOG
    from surgpath.feedback import HAPTIC_KEYS, SAMPLE_KEYS

    missing = [k for k in (*SAMPLE_KEYS, *HAPTIC_KEYS) if f'"{k}"' not in STREAM_EPILOG]
    assert missing == []
