"""Where a command may write one output file: the checks made before any work.

A command's file output (a tracked trajectory, a tracker report, a stream log, an HTML
report, a screenshot, an ONNX export) must not replace an input, a trial a dataset lists,
or any existing file that is not an earlier output of the same kind: a user's notes, a
trial or a figure given as ``--out`` by mistake would be lost. Each kind says how an
earlier output of its own is recognised (its ``format`` field, a generator mark, its
sidecar's provenance); anything else is refused with one line, and nothing is written.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import check_output_path, read_marked_json, same_file

__all__ = [
    "check_not_a_trial",
    "check_output_file",
    "dataset_listing",
    "earlier_marked_json",
    "earlier_with_prefix",
    "sidecar_provenance",
]

#: ``earlier(path)``: why the existing file ``path`` is not an earlier output of the kind,
#: in a few words whose subject is the file (``"has format None, not 'x'"``); ``""`` when it is.
Earlier = Callable[[Path], str]


def check_output_file(
    path: str | os.PathLike[str],
    what: str,
    *,
    inputs: Sequence[tuple[str | os.PathLike[str], str]] = (),
    earlier: Earlier | None = None,
    suffixes: Sequence[str] | None = None,
    flag: str = "--out",
) -> Path:
    """Refuse, before any work, a file output that would replace what is not one of its kind.

    In order: the path must be writable as a file (:func:`surgpath.io_utils.check_output_path`:
    not a folder, not a fifo or a device); its suffix one of ``suffixes``; not the same file
    as an input (through ``./``, a symbolic or a hard link: :func:`surgpath.io_utils.same_file`);
    not a file a dataset's ``manifest.csv`` lists (:func:`dataset_listing`); and, where it
    exists, ``earlier`` must recognise it as an earlier output of this kind (without
    ``earlier`` no existing file is replaced).

    Parameters
    ----------
    path : str or PathLike
        The file to write.
    what : str
        The kind of output in words, without article (``"tracker report"``), for the message.
    inputs : sequence of (path, str)
        The command's input files and what each is (``"the video"``).
    earlier : callable, optional
        ``earlier(path)``: ``""`` when the existing ``path`` is an earlier output of this
        kind, else why not (see :data:`Earlier`).
    suffixes : sequence of str, optional
        The suffixes allowed (lower case, with the dot); default: any.
    flag : str
        The option that named the path, for the advice (``--report``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SurgpathInputError
        One line naming the path, what it would replace, and what to do.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> check_output_file(d / "r.json", "tracker report") == d / "r.json"
    True
    >>> _ = (d / "notes.json").write_text("precious")
    >>> check_output_file(d / "notes.json", "tracker report")
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: ...: exists; not overwritten, choose another --out or ...
    """
    dest = check_output_path(path)
    if suffixes is not None and dest.suffix.lower() not in suffixes:
        allowed = " or ".join(suffixes)
        raise SurgpathInputError(f"{flag} must be a {allowed} file", path=dest)
    for given, name in inputs:
        if same_file(dest, given):
            raise SurgpathInputError(
                f"is {name}; not overwritten, choose another {flag}", path=dest
            )
    check_not_a_trial(dest, flag)
    if dest.exists() or dest.is_symlink():
        if earlier is None:
            raise SurgpathInputError(
                f"exists; not overwritten, choose another {flag} or remove it", path=dest
            )
        why = earlier(dest)
        if why:
            raise SurgpathInputError(
                f"exists and is not an earlier {what} (it {why}); not overwritten, choose "
                f"another {flag} or remove it",
                path=dest,
            )
    return dest


def earlier_marked_json(
    formats: str | Sequence[str], kind: str, legacy_keys: Sequence[str] = ()
) -> Earlier:
    """An :data:`Earlier` test for JSON outputs that carry a ``format`` field.

    Parameters
    ----------
    formats : str or sequence of str
        The format, or formats, an earlier output has.
    kind : str
        The kind of file in words, with its article (``"a tracker report"``).
    legacy_keys : sequence of str
        Where given, a JSON object with no ``format`` but every one of these keys is an
        earlier output too (written before the kind had a format).

    Returns
    -------
    callable
        ``earlier(path)``: ``""`` for a JSON object of one of ``formats`` (or a legacy one),
        else why not.

    Examples
    --------
    >>> import json, tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> _ = (d / "old.json").write_text(json.dumps({"video": "v.mp4", "runs": []}))
    >>> earlier_marked_json("surgpath-x", "a report", legacy_keys=("video", "runs"))(d / "old.json")
    ''
    >>> earlier_marked_json("surgpath-x", "a report")(d / "old.json")
    "is not a report (format None, not 'surgpath-x')"
    """
    wanted = (formats,) if isinstance(formats, str) else tuple(formats)

    def earlier(path: Path) -> str:
        if not path.is_file() or path.is_symlink():
            return "is not a plain file"
        info, why = read_marked_json(path, wanted, kind=kind)
        if why and legacy_keys and info is not None and "format" not in info:
            if all(k in info for k in legacy_keys):
                return ""
        return why

    return earlier


def earlier_with_prefix(prefix: bytes, mark: bytes, kind: str, limit: int = 1 << 16) -> Earlier:
    """An :data:`Earlier` test for binary or text outputs: a file that starts with ``prefix``
    and holds ``mark`` within its first ``limit`` bytes (a PNG's signature and the
    ``Software`` text surgpath writes, an HTML report's generator mark).

    Parameters
    ----------
    prefix : bytes
        The bytes such a file starts with (``b""``: any).
    mark : bytes
        Bytes that surgpath writes near the start of every such file.
    kind : str
        The kind in words, with its article (``"a surgpath screenshot"``).
    limit : int
        How many leading bytes are searched for ``mark``.

    Returns
    -------
    callable
        ``earlier(path)``: ``""`` for such a file, else why not.
    """

    def earlier(path: Path) -> str:
        if not path.is_file() or path.is_symlink():
            return "is not a plain file"
        try:
            with open(path, "rb") as fh:
                head = fh.read(limit)
        except OSError as err:
            return f"cannot be read ({err.strerror or err})"
        if not head.startswith(prefix) or mark not in head:
            return f"is not {kind}"
        return ""

    return earlier


def check_not_a_trial(path: str | os.PathLike[str], flag: str = "--out") -> None:
    """Refuse to write a file that a dataset's ``manifest.csv`` lists (:func:`dataset_listing`).

    Parameters
    ----------
    path : str or PathLike
        A file that is to be written.
    flag : str
        The option that named it, for the advice.

    Raises
    ------
    SurgpathInputError
        One line naming the file and the dataset.
    """
    listed = dataset_listing(path)
    if listed is not None:
        raise SurgpathInputError(
            f"is a trial of the dataset {listed} (its manifest.csv lists it); not "
            f"overwritten, choose another {flag}",
            path=path,
        )


def sidecar_provenance(side: Path) -> tuple[dict[str, Any], dict[str, Any], str]:
    """The ``meta`` of an existing trajectory sidecar and its ``provenance``, for the
    ``earlier`` tests that know a command's trajectories by what wrote them.

    Parameters
    ----------
    side : Path
        An existing trajectory sidecar (:func:`surgpath.trajectory.sidecar_path`).

    Returns
    -------
    meta, provenance : dict
        The sidecar's ``meta`` and ``meta.provenance`` (empty where absent or not objects).
    why : str
        ``""``; or, for a file that is no trajectory sidecar (unreadable, another format),
        ``its sidecar <name> <why>`` with both dicts empty.
    """
    from surgpath.trajectory import SIDECAR_FORMAT  # the trajectory module imports io_utils

    info, why = read_marked_json(side, SIDECAR_FORMAT, kind="a trajectory sidecar")
    if info is None or why:
        return {}, {}, f"its sidecar {side.name} {why}"
    meta = info.get("meta") if isinstance(info.get("meta"), dict) else {}
    prov = meta.get("provenance") if isinstance(meta.get("provenance"), dict) else {}
    return meta, prov, ""


def dataset_listing(path: str | os.PathLike[str]) -> Path | None:
    """The dataset folder above ``path`` whose ``manifest.csv`` lists it (None: none does).

    Parameters
    ----------
    path : str or PathLike
        A file that is to be written.

    Returns
    -------
    Path or None
        The dataset folder, or None.
    """
    from surgpath.trajectory import read_manifest  # the trajectory module imports io_utils

    target = os.path.normcase(os.path.realpath(path))
    for folder in Path(os.path.realpath(path)).parents:
        if not (folder / "manifest.csv").is_file():
            continue
        try:
            records = read_manifest(folder, require_files=False)
        except SurgpathInputError:
            continue
        for r in records:
            if os.path.normcase(os.path.realpath(r["path"])) == target:
                return folder
    return None
