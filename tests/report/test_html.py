"""The HTML report is self-contained and escapes its content."""

from __future__ import annotations

import base64
import re

import numpy as np

from surgpath.report.html import Figure, Section, Table, render_report, write_report


def _png(path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot(np.arange(5))
    fig.savefig(path)
    plt.close(fig)
    return path


def test_report_embeds_figures_and_has_no_external_resources(tmp_path):
    png = _png(tmp_path / "f.png")
    sec = Section(
        "Results",
        paragraphs=["plain text"],
        tables=[Table(["name", "value"], [["a<b", 1.23456], ["nan", float("nan")]])],
        figures=[Figure(png, "a figure")],
        caveats=["be careful"],
    )
    out = write_report(tmp_path / "r.html", "T & title", [sec])
    text = out.read_text()
    assert "T &amp; title" in text
    assert "a&lt;b" in text and "1.235" in text and "–" in text
    m = re.search(r"data:image/png;base64,([A-Za-z0-9+/=]+)", text)
    assert m and base64.b64decode(m.group(1)) == png.read_bytes()
    assert not re.search(r"(src|href)=['\"]https?://", text)


def test_render_report_is_deterministic():
    sec = Section("S", tables=[Table(["a"], [[1]])])
    assert render_report("x", [sec]) == render_report("x", [sec])
