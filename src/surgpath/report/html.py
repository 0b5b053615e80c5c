"""A self-contained HTML report: sections of text, tables and embedded PNG figures.

The report carries everything inside one file (figures as base64 data URIs), so it can be
mailed or archived and read without the program.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from surgpath.io_utils import atomic_write_text

HTML_START = "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
"""How every report surgpath writes begins."""
GENERATOR_MARK = '<meta name="generator" content="surgpath'
"""The mark near the top of every report surgpath writes (followed by `` <command>">``)."""

_CSS = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#1d2430;line-height:1.45}
h1{border-bottom:3px solid #2b6cb0;padding-bottom:.2em}
h2{margin-top:2em;border-bottom:1px solid #cbd5e0;padding-bottom:.15em;color:#2b4c7e}
.wide{overflow-x:auto} table{border-collapse:collapse;margin:1em 0;font-size:.92em}
th,td{border:1px solid #cbd5e0;padding:.3em .6em;text-align:right}
th{background:#edf2f7} td:first-child,th:first-child{text-align:left}
figure{margin:1.2em 0} figure img{max-width:100%;border:1px solid #e2e8f0}
figcaption{font-size:.9em;color:#4a5568}
.caveat{background:#fffaf0;border-left:4px solid #dd6b20;padding:.6em 1em;margin:1em 0}
.meta{font-size:.85em;color:#4a5568} code{background:#edf2f7;padding:0 .25em}
dl{margin:1em 0} dt{font-weight:600;margin-top:.5em} dd{margin:0 0 0 1.5em}
"""


@dataclass
class Table:
    """A table: column names, rows of cells, optional caption."""

    columns: Sequence[str]
    rows: Sequence[Sequence[Any]]
    caption: str = ""


@dataclass
class Figure:
    """A PNG figure file and its caption (embedded into the HTML)."""

    path: Path
    caption: str = ""


@dataclass
class Section:
    """A report section: a title, paragraphs, definitions, tables, figures and caveats, in
    that order. ``definitions`` are (term, HTML text) pairs, rendered as a definition list
    (a glossary); the term is escaped, the text inserted as HTML like a paragraph."""

    title: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    caveats: list[str] = field(default_factory=list)
    definitions: list[tuple[str, str]] = field(default_factory=list)


def format_number(x: float) -> str:
    """A table cell's number: three decimals, or three significant digits below 0.01.

    Trailing zeros go (``1.500`` is ``1.5``, ``100.000`` is ``100``), a value that rounds to
    zero is ``0`` (never ``-0.000``), and very large or small values use an exponent.

    Parameters
    ----------
    x : float

    Returns
    -------
    str

    Examples
    --------
    >>> [format_number(v) for v in (1.5, 100.0, 43.1657, -0.0001, 0.0017126, 2.214e-4)]
    ['1.5', '100', '43.166', '-0.0001', '0.00171', '0.000221']
    >>> [format_number(v) for v in (-1e-12, 0.0, 1234567.0, 3e-9)]
    ['0', '0', '1.235e+06', '3e-09']
    """
    if x == 0 or abs(x) < 1e-10:
        return "0"
    if abs(x) >= 1e5 or abs(x) < 1e-4:
        return f"{x:.4g}" if abs(x) >= 1e5 else f"{x:.3g}"
    text = f"{x:.3f}" if abs(x) >= 0.01 else f"{x:.3g}"
    if "e" in text:  # .3g of a value just under 0.01
        text = f"{x:.5f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _fmt(cell: Any) -> str:
    if cell is None:  # an undefined value (NaN in the JSON it came from)
        return "–"
    if isinstance(cell, float):
        if math.isnan(cell):
            return "–"
        return format_number(cell)
    return html.escape(str(cell))


def table_html(table: Table) -> str:
    """Render one :class:`Table` as an HTML ``<table>``.

    Parameters
    ----------
    table : Table
        Column names and caption are escaped; float cells go through :func:`format_number`,
        and None or NaN cells show as a dash.

    Returns
    -------
    str
        The table inside a horizontally scrolling ``<div class='wide'>``.
    """
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in table.columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{_fmt(c)}</td>" for c in row) + "</tr>" for row in table.rows
    )
    cap = f"<caption>{html.escape(table.caption)}</caption>" if table.caption else ""
    table = f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    return f"<div class='wide'>{table}</div>"


def figure_html(fig: Figure) -> str:
    """Render one :class:`Figure` with the PNG embedded as a data URI.

    Parameters
    ----------
    fig : Figure
        The PNG file is read now; its caption is escaped and also used as the ``alt`` text.

    Returns
    -------
    str
        A ``<figure>`` element.
    """
    data = base64.b64encode(Path(fig.path).read_bytes()).decode("ascii")
    cap = f"<figcaption>{html.escape(fig.caption)}</figcaption>" if fig.caption else ""
    alt = html.escape(fig.caption)
    return f'<figure><img alt="{alt}" src="data:image/png;base64,{data}">{cap}</figure>'


def render_report(
    title: str, sections: Sequence[Section], footer: str = "", generator: str = "report"
) -> str:
    """The whole report as one HTML string (no external resources).

    Parameters
    ----------
    title : str
        Page title and heading (escaped).
    sections : sequence of Section
        In order; section titles and definition terms are escaped, paragraphs, definition
        texts and caveats are inserted as HTML.
    footer : str
        HTML for a small line at the end, after a rule; empty: none.
    generator : str
        What wrote it (``"suggest"``), in the generator mark (:data:`GENERATOR_MARK`) by
        which a later run recognises the file as a report of surgpath's.

    Returns
    -------
    str
        A complete HTML document ending in a newline.
    """
    parts = [
        HTML_START,
        f'{GENERATOR_MARK} {html.escape(generator, quote=True)}">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    for sec in sections:
        parts.append(f"<h2>{html.escape(sec.title)}</h2>")
        parts.extend(f"<p>{p}</p>" for p in sec.paragraphs)
        if sec.definitions:
            items = "".join(
                f"<dt>{html.escape(term)}</dt><dd>{text}</dd>" for term, text in sec.definitions
            )
            parts.append(f"<dl>{items}</dl>")
        parts.extend(table_html(t) for t in sec.tables)
        parts.extend(figure_html(f) for f in sec.figures)
        parts.extend(f"<div class='caveat'>{c}</div>" for c in sec.caveats)
    if footer:
        parts.append(f"<hr><p class='meta'>{footer}</p>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def write_report(
    path: str | Path,
    title: str,
    sections: Sequence[Section],
    footer: str = "",
    generator: str = "report",
) -> Path:
    """Write the report atomically to ``path`` and return it.

    Parameters
    ----------
    path : str or Path
        The HTML file to write.
    title : str
        As in :func:`render_report`.
    sections : sequence of Section
        As in :func:`render_report`.
    footer : str
        As in :func:`render_report`.
    generator : str
        As in :func:`render_report`.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    atomic_write_text(path, render_report(title, sections, footer, generator))
    return path


def earlier_report(generator: str, old_footer: str | None = None) -> Callable[[Path], str]:
    """An ``earlier(path)`` test (:func:`surgpath.output_files.check_output_file`) for a report.

    A report written by surgpath ``generator`` carries :data:`GENERATOR_MARK` near its top;
    one written before the mark existed is recognised by how it begins
    (:data:`HTML_START`) and, with ``old_footer``, by the footer line it ends with.

    Parameters
    ----------
    generator : str
        As given to :func:`write_report` (``"suggest"``).
    old_footer : str, optional
        The footer HTML the command wrote before the mark; None: unmarked files are refused.

    Returns
    -------
    callable
        ``earlier(path)``: ``""`` for such a report, else why not.
    """
    from surgpath.output_files import earlier_with_prefix

    kind = f"a report of surgpath {generator}"
    mark = f'{GENERATOR_MARK} {html.escape(generator, quote=True)}">'.encode()
    marked = earlier_with_prefix(HTML_START.encode(), mark, kind, limit=4096)
    tail = None if old_footer is None else f"<hr><p class='meta'>{old_footer}</p>\n</body></html>\n"

    def earlier(path: Path) -> str:
        why = marked(path)
        if not why or tail is None or why != f"is not {kind}":
            return why
        try:
            with open(path, "rb") as fh:
                head = fh.read(len(HTML_START))
                size = fh.seek(0, 2)
                fh.seek(max(0, size - len(tail.encode())))
                end = fh.read()
        except OSError as err:
            return f"cannot be read ({err.strerror or err})"
        if head == HTML_START.encode() and end == tail.encode():
            return ""
        return why

    return earlier
