"""Provenance records name the CPU: the same seeded training differs across CPUs."""

from __future__ import annotations

import platform

from surgpath import io_utils
from surgpath.io_utils import cpu_model, library_versions


def test_cpu_model_reads_the_first_model_name_line(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text(
        "processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 9B14\n\n"
        "processor\t: 1\nmodel name\t: Other\n",
        encoding="utf-8",
    )
    assert cpu_model(info) == "AMD EPYC 9B14"


def test_cpu_model_falls_back_to_the_platform(tmp_path):
    fallback = platform.processor() or platform.machine() or "unknown"
    empty = tmp_path / "cpuinfo"
    empty.write_text("processor\t: 0\nmodel name\t:   \n", encoding="utf-8")
    assert cpu_model(empty) == fallback
    assert cpu_model(tmp_path / "missing") == fallback


def test_library_versions_record_the_cpu(tmp_path, monkeypatch):
    # oracle: a cpuinfo file with a known model name line; library_versions must record
    # exactly what cpu_model reads from it (cpu_model's default file redirected to it)
    info = tmp_path / "cpuinfo"
    info.write_text(
        "processor\t: 0\nvendor_id\t: GenuineIntel\nmodel name\t: Test CPU 9000 @ 1.00GHz\n",
        encoding="utf-8",
    )
    real = io_utils.cpu_model
    monkeypatch.setattr(io_utils, "cpu_model", lambda cpuinfo=info: real(cpuinfo))
    v = library_versions()
    assert v["cpu"] == "Test CPU 9000 @ 1.00GHz"
    assert {"python", "platform", "surgpath", "numpy", "scipy"} <= set(v)
