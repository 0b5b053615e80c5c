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


# -- a start that fails or is interrupted leaves an existing --out as it was ---------------


EARLIER_LOG = b'{"v":1,"kind":"sample","index":0,"earlier":"run"}\n'
EARLIER_SUMMARY = b'{"format": "surgpath-stream-summary", "earlier": "summary"}\n'


def _existing_out(tmp_path):
    """An --out file and its summary from an earlier run: their bytes must survive."""
    out = tmp_path / "run.jsonl"
    out.write_bytes(EARLIER_LOG)
    out.with_suffix(".json").write_bytes(EARLIER_SUMMARY)
    return out


def _unchanged(out) -> bool:
    return (
        out.read_bytes() == EARLIER_LOG
        and out.with_suffix(".json").read_bytes() == EARLIER_SUMMARY
        and sorted(p.name for p in out.parent.iterdir()) == ["run.json", "run.jsonl"]
    )


def test_tcp_port_in_use_leaves_an_existing_out_as_it_was(stream_files, tmp_path, capsys):
    out = _existing_out(tmp_path)
    busy = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    busy.bind(("127.0.0.1", 0))
    busy.listen(1)
    try:
        argv = [*_base(stream_files), "--novice", str(stream_files["novice"])]
        argv += ["--out", str(out), "--tcp", str(busy.getsockname()[1])]
        assert main(argv) == 2
    finally:
        busy.close()
    err = capsys.readouterr().err
    assert "cannot listen" in err and err.count("\n") == 1
    assert _unchanged(out)


@pytest.mark.parametrize(
    ("where", "argv_extra"),
    [
        ("surgpath.feedback.sinks.TcpServerSink.wait_for_clients", ["--wait-clients", "1"]),
        ("surgpath.feedback.stream.SuggestionEngine.warm_up", []),
    ],
)
def test_ctrl_c_before_the_stream_leaves_an_existing_out_as_it_was(
    stream_files, tmp_path, monkeypatch, capsys, where, argv_extra
):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(where, interrupted)
    out = _existing_out(tmp_path)
    argv = [*_base(stream_files), "--novice", str(stream_files["novice"]), "--out", str(out)]
    assert main([*argv, "--tcp", "0", *argv_extra]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert _unchanged(out)


def test_sigterm_during_warm_up_cleans_up_and_leaves_an_existing_out(stream_files, tmp_path):
    """In a process of its own (SIGTERM's default would end the test run)."""
    import os
    import subprocess
    import sys

    out = _existing_out(tmp_path)
    argv = [*_base(stream_files), "--novice", str(stream_files["novice"]), "--out", str(out)]
    code = (
        "import os, signal, sys, time\n"
        "from surgpath.feedback.stream import SuggestionEngine\n"
        "def warm_up(self, *a, **k):\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    time.sleep(30)\n"
        "SuggestionEngine.warm_up = warm_up\n"
        "from surgpath.cli import main\n"
        f"sys.exit(main({argv!r}))\n"
    )
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env
    )
    assert proc.returncode == 130, (proc.returncode, proc.stderr)
    assert proc.stderr.strip().splitlines()[-1] == "surgpath: interrupted"
    assert _unchanged(out)


def test_stdin_at_twice_the_experts_rate_is_refused_and_out_is_kept(
    stream_files, tmp_path, monkeypatch, capsys
):
    lines = "".join(json.dumps({"t": i / 60, "x": 0.01 * i, "y": 1.0}) + "\n" for i in range(40))
    monkeypatch.setattr("sys.stdin", io.StringIO(lines))
    out = _existing_out(tmp_path)
    assert main([*_base(stream_files), "--stdin", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("surgpath: error: <stdin>, line 17:") and err.count("\n") == 1
    assert "60 Hz" in err and "expert is sampled at 30 Hz" in err
    assert _unchanged(out)


def test_a_novice_under_half_the_models_rate_is_named(stream_files, tmp_path, capsys):
    # at another rate a novice is streamed at its own (session 20: resampled at each
    # update, tests/feedback/test_stream_rates_s20.py); under half the model's it is refused
    from surgpath.trajectory import read_trajectory, write_trajectory

    novice = read_trajectory(stream_files["novice"])
    slow = tmp_path / "N12.csv"
    write_trajectory(novice.replace(rate=12.0, times=None), slow)
    argv = [*_base(stream_files), "--novice", str(slow)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"surgpath: error: {slow}: ")
    assert "sampled at 12 Hz, under 1/2 of the model's 30 Hz" in err and err.count("\n") == 1


def test_an_expert_shorter_than_a_window_is_named(stream_files, tmp_path, capsys):
    from surgpath.trajectory import read_trajectory, write_trajectory

    short = tmp_path / "E_short.csv"
    write_trajectory(read_trajectory(stream_files["expert"]).slice(0, 20), short)
    argv = ["stream", str(stream_files["model"]), "--expert", str(short)]
    assert main([*argv, "--novice", str(stream_files["novice"])]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"surgpath: error: {short}: expert path of 20 samples is shorter")
    assert err.count("\n") == 1


def test_a_lookahead_too_long_for_a_datagram_is_refused(stream_files, capsys):
    argv = [*_base(stream_files), "--novice", str(stream_files["novice"]), "--udp", "9"]
    assert main([*argv, "--lookahead", "1600"]) == 2
    err = capsys.readouterr().err
    assert "65000-byte UDP datagram limit" in err and err.count("\n") == 1
    most = int(re.search(r"--lookahead (\d+) or fewer", err).group(1))
    assert 500 < most < 1600


def test_the_datagram_estimate_bounds_real_messages(stream_files, capsys):
    """The estimate that refuses a long --lookahead is not below what messages take."""
    from surgpath.cli.stream_cmds import _udp_message_bytes

    argv = [*_base(stream_files), "--novice", str(stream_files["novice"])]
    assert main([*argv, "--lookahead", "40", "--stdout"]) == 0
    lines = capsys.readouterr().out.splitlines()
    biggest = max(len(x.encode()) for x in lines)
    estimate, _ = _udp_message_bytes(("x", "y"), "mm", 40)
    assert biggest <= estimate < 1.5 * biggest


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--speed", "2"], "--speed sets the pace of --realtime"),
        (["--steps", "0"], "--steps must be at least 1"),
        (["--tcp", "0", "--tcp-max-lag", "0"], "--tcp-max-lag must be positive"),
    ],
)
def test_options_without_effect_are_refused(stream_files, capsys, extra, match):
    argv = [*_base(stream_files), "--novice", str(stream_files["novice"])]
    assert main([*argv, *extra]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1


def test_stream_help_says_what_a_short_novice_and_a_slow_reader_get():
    from surgpath.cli.stream_cmds import STREAM_EPILOG

    text = " ".join(STREAM_EPILOG.split())
    assert "shorter than --span gets no update: it is streamed unchanged" in text
    assert "--tcp-max-lag" in text and '"unsent"' in text and "at most 2 s" in text
