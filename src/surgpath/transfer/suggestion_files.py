"""Where ``surgpath suggest`` may write: the checks made before any construction.

A suggestion CSV (with its sidecar, and the trainee's HTML page) must not replace an input,
a file of a data set or model, or any trajectory that is not an earlier suggestion.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import check_output_path, same_file
from surgpath.output_files import check_not_a_trial, check_output_file, sidecar_provenance
from surgpath.trajectory import sidecar_path

__all__ = ["SUGGESTION_KIND", "check_suggestion_out"]

#: the ``kind`` in the provenance of a suggestion written by ``surgpath suggest``
SUGGESTION_KIND = "surgpath-suggestion"


def check_suggestion_out(
    out: str | Path,
    inputs: Sequence[tuple[str | Path, str]],
    folders: Sequence[tuple[str | Path, str]] = (),
    report: str | Path | None = None,
) -> Path:
    """Refuse, before any construction, a suggestion CSV that would replace what is not one.

    The CSV, its sidecar (:func:`~surgpath.trajectory.sidecar_path`) and the report must
    not be an input file or its sidecar (the same file through ``./``, a symbolic or a hard
    link: resolved paths and :func:`os.path.samefile`), nor lie inside an input folder (a
    saved reference, a model). The CSV must not be a file a dataset's ``manifest.csv``
    lists (in any folder above it), and where the CSV or its sidecar exists, the sidecar
    must be that of an earlier suggestion of ``surgpath suggest`` (its provenance
    ``kind`` :data:`SUGGESTION_KIND`, or, written before it had one, a ``construction``
    and a ``novice_file``). The report must be an ``.html`` file that no manifest lists,
    and an existing one an earlier report of ``surgpath suggest``
    (:func:`surgpath.report.suggestion.earlier_suggestion_report`). Nothing is written.

    Parameters
    ----------
    out : str or Path
        The ``.csv`` to write.
    inputs : sequence of (path, str)
        The input trajectory files and what each is (``"the novice"``, ``"expert 1"``).
    folders : sequence of (path, str)
        Input folders and what each is (``"the expert reference"``, ``"the guide model"``).
    report : str or Path, optional
        The HTML report to write too.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    SurgpathInputError
        One line naming the file that would be replaced and what it is, or an output that
        cannot be written (:func:`surgpath.io_utils.check_output_path`).
    """
    out = Path(out)
    if out.suffix.lower() != ".csv":
        raise SurgpathInputError("--out must be a .csv file", path=out)
    for path in (out, report):  # a folder in the way, an unwritable folder
        if path is not None:
            check_output_path(path)
    side = sidecar_path(out)
    written = [(out, "the suggestion"), (side, "its sidecar")]
    if report is not None:
        written.append((Path(report), "the report"))
    for w, wname in written:
        for i, iname in inputs:
            i = Path(i)
            for q, qname in ((i, iname), (sidecar_path(i), f"{iname}'s sidecar")):
                if same_file(w, q):
                    raise SurgpathInputError(
                        f"{wname} {w.name} would overwrite {qname} ({q}); not overwritten, "
                        "choose another --out",
                        path=out,
                    )
        for d, dname in folders:
            if _inside(w, Path(d)):
                raise SurgpathInputError(
                    f"{wname} {w.name} would be written into {dname} ({d}); choose another --out",
                    path=out,
                )
    if report is not None:
        from surgpath.report.suggestion import earlier_suggestion_report

        check_output_file(
            report,
            "suggestion report",
            earlier=earlier_suggestion_report,
            suffixes=(".html", ".htm"),
            flag="--report",
        )
    check_not_a_trial(out)
    if any(q.exists() or q.is_symlink() for q in (out, side)):
        why = _not_a_suggestion(side)
        if why:
            raise SurgpathInputError(
                f"exists and is not an earlier suggestion ({why}); not overwritten, choose "
                "another --out",
                path=out,
            )
    return out


def _inside(path: Path, folder: Path) -> bool:
    """Whether ``path`` lies inside the existing folder ``folder`` (resolved)."""
    if not folder.is_dir():
        return False
    here, there = os.path.realpath(path), os.path.realpath(folder)
    return os.path.commonpath([here, there]) == there


def _not_a_suggestion(side: Path) -> str:
    """Why ``side`` is not the sidecar of an earlier suggestion (empty: it is one)."""
    if not side.is_file():
        return f"no sidecar {side.name} says so"
    _, prov, why = sidecar_provenance(side)
    if why:
        return why
    kind = prov.get("kind")
    if kind == SUGGESTION_KIND:
        return ""
    if kind is None and "construction" in prov and "novice_file" in prov:
        return ""  # written by surgpath suggest before the kind was recorded
    what = f"a {kind}" if kind else "a trajectory that surgpath suggest did not write"
    return f"its sidecar {side.name} describes {what}"
