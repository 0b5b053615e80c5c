"""Small I/O helpers: atomic writes, hashing, provenance."""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import math
import os
import platform
import re
import shutil
import sys
import tempfile
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from surgpath.errors import SurgpathInputError


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; rename it onto ``path`` only on success.

    Parameters
    ----------
    path : str or PathLike
        Final destination. Its parent folder is created if needed.
    mode : str
        ``"w"`` (text) or ``"wb"`` (binary).
    **kwargs
        Passed to :func:`open` (e.g. ``newline=""``, ``encoding``).

    Yields
    ------
    file object
        Write to it; on an exception the temporary file is removed and ``path`` is untouched.

    Raises
    ------
    SurgpathInputError
        ``path`` is a folder, or exists and is not a regular file (``/dev/null``, a named
        pipe): the rename would replace the device or pipe itself.
    OSError
        When the file cannot be written (a read-only folder, a full disk). The error names
        ``path``, never the temporary file, and keeps its type and errno.
    """
    dest = Path(path)
    if dest.is_dir():
        raise SurgpathInputError("is a folder; give a file name to write", path=dest)
    if dest.exists() and not dest.is_file():  # renaming onto /dev/null would replace it
        raise SurgpathInputError(
            "is not a regular file (a device, pipe or socket); not replaced", path=dest
        )
    make_parent(dest)
    if "b" not in mode:
        kwargs.setdefault("encoding", "utf-8")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    except OSError as err:
        raise _naming(err, dest) from err
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            try:
                fh.flush()
                os.fsync(fh.fileno())
            except OSError as err:
                raise _naming(err, dest) from err
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600 files; give the usual mode
        os.replace(tmp, dest)
    except OSError as err:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if err.filename == tmp:  # the caller's own write or the rename: name the file asked for
            raise _naming(err, dest) from err
        raise
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _naming(err: OSError, dest: Path) -> OSError:
    """``err`` (same type and errno) about ``dest`` instead of a temporary file."""
    if err.errno is None:
        return err
    return type(err)(err.errno, err.strerror, str(dest))


def make_parent(path: str | os.PathLike[str]) -> Path:
    """Create the folder ``path`` is to be written in (and its parents), if needed.

    Parameters
    ----------
    path : str or PathLike
        A file or folder about to be written.

    Returns
    -------
    Path
        Its parent folder.

    Raises
    ------
    SurgpathInputError
        When a file stands where a folder on the way must be, or the folder cannot be made.
    """
    parent = Path(path).parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise SurgpathInputError(
            "cannot write here: a file stands where a folder on this path must be", path=path
        ) from None
    except OSError as err:
        raise SurgpathInputError(f"cannot create the folder: {err.strerror}", path=parent) from None
    return parent


def check_output_path(path: str | os.PathLike[str], folder: bool = False) -> Path:
    """Check, before any work, that ``path`` can be written as a file (or a folder).

    Nothing is created. Commands call this first, so that a long run does not end in an
    error about its output.

    Parameters
    ----------
    path : str or PathLike
        The output to be written.
    folder : bool
        ``path`` is to be a folder (else a file).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SurgpathInputError
        ``path`` is a folder where a file must go (or a file where a folder must go), an
        existing non-regular file (a fifo, a device) where a file must go, a file stands
        where a folder on the way must be, or the nearest existing folder is not writable.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> check_output_path(d / "new" / "p.csv") == d / "new" / "p.csv"
    True
    >>> check_output_path(d)
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: ...: is a folder; give a file name to write
    """
    dest = Path(path)
    if not folder and dest.is_dir():
        raise SurgpathInputError("is a folder; give a file name to write", path=dest)
    if folder and dest.exists() and not dest.is_dir():
        raise SurgpathInputError("is a file; give a folder to write into", path=dest)
    if not folder and dest.exists() and not dest.is_file():
        # a fifo would block the write forever, a device would swallow it
        raise SurgpathInputError(
            "is not a regular file (a pipe or a device); give a file name", path=dest
        )
    here = dest.parent
    while not here.exists() and here != here.parent:
        here = here.parent
    if not here.is_dir():
        raise SurgpathInputError(
            "cannot write here: a file stands where a folder on this path must be", path=dest
        )
    if not os.access(here, os.W_OK | os.X_OK):
        raise SurgpathInputError("cannot write here: the folder is not writable", path=here)
    return dest


# Folders surgpath writes and replaces: the format of the marker file, the files every such
# folder holds and those it may hold besides. ``check_replaceable`` replaces only a folder of
# exactly these files (a user's own file in it, or a folder that merely has a file of the
# marker's name, is refused), so the folder's replacement deletes nothing surgpath did not
# write. Kept in step with surgpath.skill.store and surgpath.transfer.reference (tested).
FOLDER_KINDS: dict[tuple[str, str], tuple[tuple[str, ...], tuple[str, ...]]] = {
    ("config.json", "surgpath-skill-model"): (
        ("config.json", "model.safetensors"),
        ("report.json", "judge_training.json"),
    ),
    ("reference.json", "surgpath-expert-reference"): (
        ("reference.json", "reference.safetensors"),
        (),
    ),
}


def check_replaceable(
    path: str | os.PathLike[str],
    marker: str,
    what: str,
    *,
    fmt: str | None = None,
    required: Sequence[str] | None = None,
    optional: Sequence[str] | None = None,
) -> Path:
    """Refuse to write a ``what`` folder over something else.

    An output folder may replace an empty folder, or a folder of its own kind: ``marker`` is
    a JSON object whose ``format`` field names the kind, every file of ``required`` is there
    and nothing else than ``optional`` files is. Never a file, nor a folder with other
    contents (a data set or a project given as ``--out`` by mistake, a user's notes put in a
    model folder: the replacement would delete them).

    Parameters
    ----------
    path : str or PathLike
        The output folder.
    marker : str
        The JSON file every folder of this kind holds (e.g. ``config.json``).
    what : str
        The kind, for the message (e.g. ``"skill model"``).
    fmt : str, optional
        The ``format`` the marker must have; default: the format of a kind in
        :data:`FOLDER_KINDS` for ``marker`` (any of them).
    required, optional : sequence of str, optional
        The files such a folder holds (``marker`` among them) and those it may hold besides;
        default: those of :data:`FOLDER_KINDS` for ``marker`` and ``fmt``.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SurgpathInputError
        ``path`` is a file, or a non-empty folder that is not a folder of this kind (the
        message names the marker's state or the entries that do not belong).

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> check_replaceable(d / "new", "config.json", "skill model") == d / "new"
    True
    >>> (d / "data.csv").write_text("x")
    1
    >>> check_replaceable(d, "config.json", "skill model")
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: ...: exists and is not a skill model folder (...
    """

    def why(dest: Path, entries: list[str]) -> str:
        return _not_of_kind(dest, entries, marker, fmt, required, optional)

    return check_folder_kind(path, what, why)


def check_folder_kind(
    path: str | os.PathLike[str], what: str, why: Callable[[Path, list[str]], str]
) -> Path:
    """Refuse to replace an existing folder unless it is empty or of the kind ``what``.

    The shared rule of :func:`check_replaceable` and the other kinds' checks (a data set,
    an evaluation): a path that does not exist, or an empty folder, may be written; a file
    is refused; a non-empty folder only if ``why`` finds nothing against it.

    Parameters
    ----------
    path : str or path-like
        The output folder.
    what : str
        The kind in words (``"skill model"``, ``"surgpath dataset"``), for the message.
    why : callable
        ``why(folder, sorted entry names)``: why the non-empty folder is not of the kind,
        in a few words; ``""`` when it is.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SurgpathInputError
        ``path`` is a file, a non-empty folder for which ``why`` says something, or a
        folder whose place cannot be written (:func:`check_output_path`: the folder it goes
        in is not writable), said before any work.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> _ = (d / "notes.txt").write_text("x")
    >>> check_folder_kind(d, "expert reference", lambda f, names: f"it holds {names[0]}")
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: ...: exists and is not an expert reference folder (it...
    """
    dest = Path(path)
    if not dest.exists() and not dest.is_symlink():
        check_output_path(dest, folder=True)  # a folder it cannot be written in: said now
        return dest
    if not dest.is_dir():
        raise SurgpathInputError(
            f"exists and is not {_article(what)} {what} folder (not overwritten)", path=dest
        )
    check_output_path(dest, folder=True)  # its replacement is written beside it
    entries = sorted(p.name for p in dest.iterdir())
    if not entries:
        return dest
    reason = why(dest, entries)
    if reason:
        raise SurgpathInputError(
            f"exists and is not {_article(what)} {what} folder ({reason}; not overwritten: "
            "give a new or empty folder)",
            path=dest,
        )
    return dest


def _article(word: str) -> str:
    """``"an"`` before a vowel (``an expert reference``), else ``"a"``."""
    return "an" if word[:1].lower() in "aeiou" else "a"


def check_replaceable_name(path: str | os.PathLike[str]) -> Path:
    """Refuse a folder that cannot be replaced as a whole: ``.``, ``..`` or the working folder.

    :func:`atomic_directory` moves the old folder aside and renames the new one into its
    place; the current folder (or one holding it) would be pulled from under the shell, and
    ``.`` or ``..`` has no name to build the new one beside.

    Parameters
    ----------
    path : str or PathLike
        The output folder.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SurgpathInputError
        ``path`` ends in ``.`` or ``..``, or is the current folder or holds it.

    Examples
    --------
    >>> check_replaceable_name(".")
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: .: ends in '.' or '..'; give the output folder by ...
    """
    dest = Path(path)
    if dest.name in ("", "..") or Path(os.path.abspath(dest)).name == "":
        raise SurgpathInputError(
            "ends in '.' or '..'; give the output folder by its name (it is replaced as a whole)",
            path=dest,
        )
    if dest.exists():
        here = Path.cwd().resolve()
        there = dest.resolve()
        if there == here or there in here.parents:
            raise SurgpathInputError(
                "is the current folder or one above it; give the output folder by its name "
                "(it is replaced as a whole)",
                path=dest,
            )
    return dest


def _not_of_kind(
    dest: Path,
    entries: list[str],
    marker: str,
    fmt: str | None,
    required: Sequence[str] | None,
    optional: Sequence[str] | None,
) -> str:
    """Why ``dest`` is not a folder of the kind (empty: it is one)."""
    if not (dest / marker).is_file():
        return f"no {marker}; it holds {some_names(entries)}"
    kinds = {f: files for (m, f), files in FOLDER_KINDS.items() if m == marker}
    if fmt is not None:
        kinds = {fmt: kinds.get(fmt, ((marker,), ()))}
    info, why = read_marked_json(dest / marker, tuple(kinds))
    if info is None or why:
        return f"its {marker} {why}"
    found = info["format"]
    need = tuple(required) if required is not None else kinds[found][0]
    may = tuple(optional) if optional is not None else kinds[found][1]
    lacking = [n for n in need if not (dest / n).is_file()]
    if lacking:
        return f"it lacks {', '.join(lacking)}"
    allowed = {marker, *need, *may}
    foreign = [
        n
        for n in entries
        if n not in allowed or (dest / n).is_symlink() or not (dest / n).is_file()
    ]
    if foreign:
        return f"it also holds {some_names(foreign)}, which such a folder does not"
    return ""


#: What :func:`json.loads` raises on text it cannot take: a syntax error
#: (:class:`json.JSONDecodeError`, a ``ValueError``), an integer beyond Python's limit of
#: digits (``ValueError``), or nesting beyond the recursion limit (``RecursionError``).
JSON_ERRORS: tuple[type[Exception], ...] = (ValueError, RecursionError)


def json_error_text(err: BaseException) -> str:
    """Say in a few words why JSON text did not parse, for a one-line error.

    Parameters
    ----------
    err : Exception
        What :func:`json.loads` raised (one of :data:`JSON_ERRORS`).

    Returns
    -------
    str
        ``line L, column C: <reason>`` for a syntax error, ``nested too deeply`` for a
        recursion error, else the error's own text.

    Examples
    --------
    >>> try:
    ...     json.loads("[" * 100_000)
    ... except JSON_ERRORS as err:
    ...     print(json_error_text(err))
    nested too deeply
    >>> try:
    ...     json.loads('{"a": 1,}')
    ... except JSON_ERRORS as err:
    ...     print(json_error_text(err))
    line 1, column 9: Expecting property name enclosed in double quotes
    """
    if isinstance(err, json.JSONDecodeError):
        return f"line {err.lineno}, column {err.colno}: {err.msg}"
    if isinstance(err, RecursionError):
        return "nested too deeply"
    return str(err)


def read_marked_json(
    path: str | os.PathLike[str], formats: str | Collection[str], kind: str | None = None
) -> tuple[dict[str, Any] | None, str]:
    """Read a JSON file that surgpath marks with its ``"format"``, and check the mark.

    The one reading of the marker files (a model's ``config.json``, a reference's
    ``reference.json``, an evaluation's ``results.json``, the sidecars of a trajectory, a
    synthetic video or an ONNX export, a tracking session): what is wrong is said in words
    whose subject is the file, for the caller to put after its name.

    Parameters
    ----------
    path : str or PathLike
        The JSON file.
    formats : str or collection of str
        The format, or the formats, the file may have.
    kind : str, optional
        The kind of file in words, with its article (``"a trajectory sidecar"``): the
        message of another format then says ``is not <kind>``; default: ``has format``.

    Returns
    -------
    info : dict or None
        The file's JSON object, also when its format is another (a caller may accept an
        older file without one); None where the file cannot be read, is not UTF-8 JSON, or
        holds another JSON value than an object.
    why : str
        ``""`` when ``info["format"]`` is one of ``formats``; else ``is not a JSON file
        surgpath wrote (<reason>)`` for a file that cannot be read or parsed, or
        ``has format <found>, not <formats>`` (``is not <kind> (format <found>, not
        <formats>)`` with ``kind``) for another format, none, or a JSON value that is not
        an object.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> _ = (d / "a.json").write_text('{"format": "surgpath-trajectory", "rate": 30}')
    >>> read_marked_json(d / "a.json", "surgpath-trajectory")
    ({'format': 'surgpath-trajectory', 'rate': 30}, '')
    >>> read_marked_json(d / "a.json", ("surgpath-skill-model", "surgpath-expert-reference"))[1]
    "has format 'surgpath-trajectory', not 'surgpath-expert-reference' or 'surgpath-skill-model'"
    >>> _ = (d / "b.json").write_text("[1, 2]")
    >>> read_marked_json(d / "b.json", "surgpath-skill-onnx", kind="an ONNX export's sidecar")
    (None, "is not an ONNX export's sidecar (format None, not 'surgpath-skill-onnx')")
    >>> _ = (d / "c.json").write_text("{oops")
    >>> read_marked_json(d / "c.json", "surgpath-trajectory")[1]  # doctest: +ELLIPSIS
    'is not a JSON file surgpath wrote (line 1, column 2: Expecting property name ...)'
    """
    wanted = {formats} if isinstance(formats, str) else set(formats)
    try:
        info = json.loads(Path(path).read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        return None, "is not a JSON file surgpath wrote (not UTF-8 text)"
    except JSON_ERRORS as err:  # a syntax error, too many digits, too deep
        return None, f"is not a JSON file surgpath wrote ({json_error_text(err)})"
    except OSError as err:
        return None, f"is not a JSON file surgpath wrote ({err.strerror or err})"
    found = info.get("format") if isinstance(info, dict) else None
    obj = info if isinstance(info, dict) else None
    if isinstance(found, str) and found in wanted:
        return obj, ""
    want = " or ".join(repr(f) for f in sorted(wanted)) or "a surgpath format"
    if kind is None:
        return obj, f"has format {found!r}, not {want}"
    return obj, f"is not {kind} (format {found!r}, not {want})"


def some_names(names: Sequence[str], most: int = 5) -> str:
    """The first ``most`` names and how many more: ``a, b, c and 4 more``.

    Parameters
    ----------
    names : sequence of str
        The names, in the order to show.
    most : int
        How many to name.

    Returns
    -------
    str

    Examples
    --------
    >>> some_names(["a", "b", "c", "d"], most=2)
    'a, b and 2 more'
    """
    more = f" and {len(names) - most} more" if len(names) > most else ""
    return ", ".join(names[:most]) + more


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (temp file, then rename).

    Parameters
    ----------
    path : str or PathLike
        Destination; its parent folder is created if needed.
    text : str
        Written as UTF-8, with no newline translation.

    Raises
    ------
    SurgpathInputError
        ``path`` is a folder.
    """
    with atomic_open(path, "w", newline="") as fh:
        fh.write(text)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temp file, then rename).

    Parameters
    ----------
    path : str or PathLike
        Destination; its parent folder is created if needed.
    data : bytes
        The file's content.

    Raises
    ------
    SurgpathInputError
        ``path`` is a folder.
    """
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def read_text(path: str | os.PathLike[str], not_text: str) -> str:
    """A UTF-8 text file's contents (a BOM dropped), or one error naming file and line.

    Parameters
    ----------
    path : str or PathLike
        The file.
    not_text : str
        The error's words for a file that is not UTF-8 text (e.g. ``"not a text CSV file"``).

    Returns
    -------
    str

    Raises
    ------
    SurgpathInputError
        ``not_text``, at the line of the first byte that is not UTF-8, and what to do: a
        UTF-16 file (a spreadsheet's "Unicode text") is named as such; any other is said
        not to be UTF-8 (Latin-1, Windows-1252), to be saved as UTF-8.
    """
    raw = Path(path).read_bytes()
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
            raise SurgpathInputError(
                f"{not_text}: it is UTF-16 text; save it as UTF-8", path=path
            ) from None
        line = raw[: err.start].count(b"\n") + 1
        raise SurgpathInputError(
            f"{not_text}: byte {err.start} is not UTF-8 (a Latin-1 or Windows export?); "
            "save it as UTF-8",
            path=path,
            line=line,
        ) from None


CSV_DELIMITERS = (",", ";", "\t")
_DECIMAL_COMMA = re.compile(r"\s*[+-]?\d*,\d+(?:[eE][+-]?\d+)?\s*")


def csv_delimiter(text: str) -> str:
    """The field separator of a CSV, from its first non-blank line.

    A comma when that line holds one; else a semicolon or a tab when it holds one (what a
    spreadsheet in a locale with decimal commas, or a tab-separated export, writes); else a
    comma (a file of one column).

    Parameters
    ----------
    text : str
        The CSV's text.

    Returns
    -------
    str
        One of :data:`CSV_DELIMITERS`.

    Examples
    --------
    >>> csv_delimiter("frame;time_s;x\\n0;0,0;1,5\\n"), csv_delimiter("\\na,b\\n")
    (';', ',')
    """
    first = next((ln for ln in io.StringIO(text) if ln.strip()), "")  # no whole-file split
    return next((d for d in CSV_DELIMITERS if d in first), ",")


def csv_rows(
    text: str,
    path: str | os.PathLike[str],
    delimiter: str | None = None,
    text_columns: Collection[str] = (),
) -> list[tuple[int, list[str]]]:
    """``(line number, cells)`` of every non-blank CSV row; blank lines counted and skipped.

    A semicolon-separated file may write numbers with a decimal comma (``-2,5e-3``): such
    cells are given back with a decimal point (``-2.5e-3``), so a spreadsheet's export in
    such a locale reads as it was meant; the cells of ``text_columns`` are kept as written
    (a trial named ``1,5`` stays ``1,5``).

    Parameters
    ----------
    text : str
        The CSV's text (:func:`read_text`).
    path : str or PathLike
        The file it came from, named in the error.
    delimiter : str, optional
        The field separator (default: :func:`csv_delimiter` of ``text``).
    text_columns : collection of str
        Names (any case) in the first row of columns that hold text, not numbers.

    Returns
    -------
    list of (int, list of str)
        1-based line numbers (a row's last line, for a quoted cell over several lines).

    Raises
    ------
    SurgpathInputError
        A malformed CSV (a cell beyond the csv module's field limit, a stray NUL): one line
        naming the file and line.

    Examples
    --------
    >>> csv_rows("a,b\\n\\n1,2\\n", "f.csv")
    [(1, ['a', 'b']), (3, ['1', '2'])]
    >>> csv_rows("a;b\\n1,5;-2\\n", "f.csv")
    [(1, ['a', 'b']), (2, ['1.5', '-2'])]
    >>> csv_rows("id;b\\n1,5;-2,5\\n", "f.csv", text_columns=("ID",))
    [(1, ['id', 'b']), (2, ['1,5', '-2.5'])]
    """
    sep = csv_delimiter(text) if delimiter is None else delimiter
    reader = csv.reader(io.StringIO(text), delimiter=sep)
    names = {c.strip().lower() for c in text_columns}
    keep: set[int] = set()  # the text columns' positions, from the first row
    out = []
    try:
        for row in reader:
            if any(c.strip() for c in row):
                if not out:
                    keep = {i for i, c in enumerate(row) if c.strip().lower() in names}
                if sep == ";":
                    row = [
                        c.replace(",", ".") if i not in keep and _DECIMAL_COMMA.fullmatch(c) else c
                        for i, c in enumerate(row)
                    ]
                out.append((reader.line_num, row))
    except csv.Error as err:
        raise SurgpathInputError(
            f"not a readable CSV ({err})", path=path, line=reader.line_num
        ) from None
    return out


def is_finite_number(value: Any) -> bool:
    """Whether a value read from JSON is a finite number (``true``/``false`` are not numbers).

    Parameters
    ----------
    value : object

    Returns
    -------
    bool

    Examples
    --------
    >>> [is_finite_number(v) for v in (3, 2.5, True, float("nan"), "1", 10**400)]
    [True, True, False, False, False, False]

    An integer too large for a float (a hand-edited file's 400 digits) is not one either:
    nothing downstream could compute with it.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int beyond the float range
        return False


def is_whole_number(value: Any) -> bool:
    """Whether a value read from JSON is a whole number (``3`` or ``3.0``; not ``true``).

    Parameters
    ----------
    value : object

    Returns
    -------
    bool

    Examples
    --------
    >>> [is_whole_number(v) for v in (3, 3.0, 2.5, True, float("inf"), "3")]
    [True, True, False, False, False, False]
    """
    return is_finite_number(value) and float(value).is_integer()


def check_known_keys(values: Mapping[str, Any], known: Iterable[str], what: str) -> None:
    """Refuse the keys of a JSON object that are not among ``known``: one line naming both.

    The unknown-key check of the parameter objects a file or a caller gives as a dict
    (:meth:`surgpath.tracking.reflections.ReflectionParams.from_dict`, a tracking
    session's ``reflection_params`` and ``lost_params``).

    Parameters
    ----------
    values : mapping
        The object read (its keys are checked, not its values).
    known : iterable of str
        The keys it may have (e.g. a dataclass's field names).
    what : str
        What the object is, for the message (``"reflection_params"``).

    Raises
    ------
    SurgpathInputError
        ``unknown <what> [<keys>] (known: <keys>)``, keys sorted.

    Examples
    --------
    >>> check_known_keys({"a": 1}, ("a", "b"), "options")
    >>> check_known_keys({"c": 1, "a": 2}, ("b", "a"), "options")
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: unknown options ['c'] (known: a, b)
    """
    allowed = set(known)
    unknown = sorted((k for k in values if k not in allowed), key=str)
    if unknown:
        raise SurgpathInputError(
            f"unknown {what} {unknown} (known: {', '.join(sorted(allowed, key=str))})"
        )


def json_finite(obj: Any) -> Any:
    """``obj`` for strict JSON: NaN and infinities (in dicts, lists, tuples) become None.

    Parameters
    ----------
    obj : object
        A float, or dicts, lists and tuples nesting them; other values are kept as they are.

    Returns
    -------
    object
        A copy with non-finite floats replaced by None (tuples become lists).

    Examples
    --------
    >>> json_finite({"a": float("nan"), "b": [1.5, float("inf")], "c": "x"})
    {'a': None, 'b': [1.5, None], 'c': 'x'}
    """
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_finite(v) for v in obj]
    if type(obj).__module__ == "numpy" and hasattr(obj, "tolist"):  # arrays, NumPy scalars
        return json_finite(obj.tolist())  # what json_default would write, as Python numbers
    return obj


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically.

    Parameters
    ----------
    path : str or PathLike
        Destination; its parent folder is created if needed.
    obj : object
        JSON-serialisable; NumPy scalars and arrays and paths are converted. Keys keep their
        order (2-space indent, trailing newline).

    Raises
    ------
    SurgpathInputError
        ``path`` is a folder.
    TypeError
        A value that cannot be serialised.

    Notes
    -----
    The file is strict JSON (RFC 8259): a NaN or an infinity is written as ``null``
    (:func:`json_finite`), since strict parsers (a browser's ``JSON.parse``, most other
    languages') refuse Python's bare ``NaN``.
    """
    text = json.dumps(
        json_finite(obj), indent=2, sort_keys=False, default=json_default, allow_nan=False
    )
    atomic_write_text(path, text + "\n")


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike[str], overwrite: bool = True) -> Iterator[Path]:
    """Build a folder in a temporary sibling and move it onto ``path`` on success.

    Parameters
    ----------
    path : str or PathLike
        Final folder.
    overwrite : bool
        Replace an existing folder at ``path`` (it is removed only after the new one is complete).

    Yields
    ------
    Path
        The temporary folder to fill.

    Raises
    ------
    SurgpathInputError
        ``path`` is a file, or a folder that cannot be replaced as a whole
        (:func:`check_replaceable_name`: ``.``, ``..``, the current folder or one holding it).
    """
    dest = check_replaceable_name(path)
    if dest.exists() and not dest.is_dir():
        raise SurgpathInputError("is a file, not a folder (not overwritten)", path=dest)
    make_parent(dest)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700 folders; give the usual mode
        if dest.exists():
            if not overwrite:
                raise FileExistsError(dest)
            old = dest.with_name(f".{dest.name}.old-{os.getpid()}")
            os.replace(dest, old)
            os.replace(tmp, dest)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def sha256_file(path: str | os.PathLike[str], chunk: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's bytes.

    Parameters
    ----------
    path : str or PathLike
        The file.
    chunk : int
        Bytes read at a time.

    Returns
    -------
    str
        64 lowercase hex digits.
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


def cpu_model(cpuinfo: str | Path = "/proc/cpuinfo") -> str:
    """The CPU's model name, for provenance: the same seeded training differs across CPUs.

    Read from the first ``model name`` line of ``cpuinfo`` (Linux); elsewhere, or when that
    file has none, the platform's processor or machine name.

    Parameters
    ----------
    cpuinfo : str or Path
        The file to read (default ``/proc/cpuinfo``).

    Returns
    -------
    str
        E.g. ``"AMD EPYC"`` or ``"Intel(R) Xeon(R) Processor"``; ``"unknown"`` at worst.
    """
    try:
        with open(cpuinfo, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                key, sep, value = line.partition(":")
                if sep and key.strip() == "model name" and value.strip():
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def library_versions() -> dict[str, str]:
    """Versions of Python, surgpath and the main libraries, and the CPU, for provenance.

    The CPU is recorded because the same seeded code trains slightly different networks on
    different CPUs (their float kernels differ; ``benchmarks/results/skill.md``, session 9).

    Returns
    -------
    dict of str to str
        ``python``, ``platform``, ``cpu``, ``surgpath``, ``numpy`` and ``scipy``, and
        ``torch``, ``cv2`` and ``av`` when already imported, each to its version (or
        description) string.
    """
    import numpy
    import scipy

    from surgpath import __version__

    out = {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu": cpu_model(),
        "surgpath": __version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
    }
    for name in ("torch", "cv2", "av"):
        mod = sys.modules.get(name)
        if mod is not None:
            out[name] = getattr(mod, "__version__", "unknown")
    return out


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether two paths name one file: existing ones by inode (hard links too), others by
    their resolved paths (``./``, ``..`` and symbolic links followed).

    Parameters
    ----------
    a, b : str or path-like
        The two paths.

    Returns
    -------
    bool

    Examples
    --------
    >>> same_file("/tmp/x.csv", "/tmp/./x.csv")
    True
    """
    a, b = Path(a), Path(b)
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.normcase(os.path.realpath(a)) == os.path.normcase(os.path.realpath(b))


def probe_writable(folder: str | Path, name: str = "file") -> None:
    """Raise ``OSError`` unless a file can be created in ``folder`` (none is left behind).

    Parameters
    ----------
    folder : str or Path
        An existing folder.
    name : str
        The file that is to be written there (names the probe: ``.<name>.*.probe``).

    Raises
    ------
    OSError
        The folder cannot take a file (read-only, missing, not a folder, full).
    """
    fd, probe = tempfile.mkstemp(prefix=f".{name}.", suffix=".probe", dir=folder)
    os.close(fd)
    os.unlink(probe)


def json_default(obj: Any) -> Any:
    """``json.dumps(default=...)`` for NumPy numbers and arrays and paths.

    Parameters
    ----------
    obj : Any
        What :mod:`json` cannot serialise by itself.

    Returns
    -------
    Any
        A NumPy scalar as a Python number, an array as nested lists, a path as a string.

    Raises
    ------
    TypeError
        Anything else (as :mod:`json` itself would).

    Examples
    --------
    >>> import numpy as np
    >>> json.dumps({"n": np.int64(3), "v": np.arange(2.0)}, default=json_default)
    '{"n": 3, "v": [0.0, 1.0]}'
    """
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
