"""JIGSAWS loader: the original release layout, as described in DESIGN.md §2.

Layout::

    <root>/<Task>/kinematics/AllGestures/<Task>_<Subject><NNN>.txt   76 numbers a row, 30 Hz
    <root>/<Task>/meta_file_<Task>.txt                               one trial a line

Kinematics columns (1-based): 1-19 master left, 20-38 master right, 39-57 slave (PSM) left,
58-76 slave right; each block is tool-tip xyz (3), rotation matrix (9), linear velocity (3),
rotational velocity (3), gripper angle (1). Meta lines are tab-separated with empty fields and
CRLF endings (we split on whitespace): trial name, skill letter ``N``/``I``/``E``, GRS total,
six GRS sub-scores.

Real copies are untidy: some kinematics files have no meta line, some are empty, some meta
lines name files that are absent. None of that is fatal: such trials are skipped or loaded
without a label, and every case is reported by name in :attr:`JigsawsResult.problems`.
A malformed file (a row of the wrong width, text in a number field, a NaN, a NUL or other
control byte, a single row, a meta line of other than 9 fields, a GRS outside 6-30 or a
sub-score outside 1-5) is an error, whichever arms and fields are loaded.

Task folders, meta files and kinematics files match the release's names in any case
(``suturing/``, ``META_FILE_Suturing.txt``, ``suturing_b001.TXT``): trials get the release's
spelling. Of two names that differ only in case the release's spelling wins (the other is
reported); with neither spelled so, the loader cannot choose and raises.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.progress import ProgressCallback, report
from surgpath.trajectory import Trajectory

TASKS = ("Knot_Tying", "Needle_Passing", "Suturing")
RATE_HZ = 30.0
N_COLUMNS = 76
ARM_OFFSETS = {"master_left": 0, "master_right": 19, "slave_left": 38, "slave_right": 57}
FIELD_OFFSETS = {
    "xyz": (0, ("x", "y", "z")),
    "rotation": (3, tuple(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))),
    "linear_velocity": (12, ("vx", "vy", "vz")),
    "rotational_velocity": (15, ("wx", "wy", "wz")),
    "gripper": (18, ("gripper",)),
}
SKILL_LETTERS = {"N": "novice", "I": "intermediate", "E": "expert"}
GRS_ITEMS = (
    "respect_for_tissue",
    "suture_needle_handling",
    "time_and_motion",
    "flow_of_operation",
    "overall_performance",
    "quality_of_final_product",
)
_WS = 32  # bytes <= 32 (space, tab, CR, LF) are whitespace
# up to this many columns, count fields (vectorised) then parse only those columns
_USECOLS_MAX = 40
# up to this many columns, convert them straight from the fixed-width cells
_CELLS_MAX = 12
_BLOCK_ROWS = 256
_TRIAL_RE = re.compile(r"^(?P<task>[A-Za-z_]+)_(?P<subject>[A-Z])(?P<number>\d{3})$")
_TRIAL_RE_ANY_CASE = re.compile(_TRIAL_RE.pattern, re.IGNORECASE)
# each GRS sub-score is 1-5, so the total of the six is 6-30
SUBSCORE_RANGE = (1.0, 5.0)
GRS_RANGE = (SUBSCORE_RANGE[0] * len(GRS_ITEMS), SUBSCORE_RANGE[1] * len(GRS_ITEMS))
_BOM = b"\xef\xbb\xbf"
# rows a trial's kinematics file must hold: one sample has no motion (and no duration)
MIN_ROWS = 2
# bytes a field of numbers may hold (whitespace is bytes <= 32, as in the fast path)
_NUMBER_BYTES = bytes(range(_WS + 1)) + b"0123456789.+-eE"


@dataclass(frozen=True)
class MetaRecord:
    """One line of a ``meta_file_<Task>.txt``."""

    trial_id: str
    letter: str
    grs: float
    subscores: dict[str, float]
    line: int


@dataclass
class JigsawsResult:
    """What :func:`load_jigsaws` found.

    Attributes
    ----------
    trajectories : list of Trajectory
        One per loaded trial, sorted by task then trial id.
    problems : list of str
        Human-readable notes: missing or empty kinematics files, missing or empty meta
        files, meta lines without a file, files without a meta line (loaded with label
        None), unexpected file names, names that differ only in case from another.
    """

    trajectories: list[Trajectory] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def parse_trial_name(name: str) -> tuple[str, str, int]:
    """Split ``Knot_Tying_B001`` into ``("Knot_Tying", "B", 1)``.

    Parameters
    ----------
    name : str
        A trial name (file stem), ``<Task>_<Subject><NNN>``: a task of letters and
        underscores, one upper-case subject letter, three digits.

    Returns
    -------
    task : str
        The task, e.g. ``"Knot_Tying"``.
    subject : str
        The subject letter, e.g. ``"B"``.
    number : int
        The trial number, e.g. ``1``.

    Raises
    ------
    SurgpathInputError
        The name does not have the ``<Task>_<Subject><NNN>`` form.
    """
    m = _TRIAL_RE.match(name)
    if m is None:
        raise SurgpathInputError(f"{name!r} is not a JIGSAWS trial name (<Task>_<S><NNN>)")
    return m["task"], m["subject"], int(m["number"])


def read_meta_file(path: str | Path) -> dict[str, MetaRecord]:
    """Parse a ``meta_file_<Task>.txt`` (CRLF, tab-separated with empty fields).

    Parameters
    ----------
    path : str or Path
        The meta file.

    Returns
    -------
    dict
        Trial id -> :class:`MetaRecord`. Blank lines are skipped.

    Raises
    ------
    SurgpathInputError
        A line without exactly 9 fields, an unknown skill letter, a non-numeric score, a GRS
        total outside 6-30 or a sub-score outside 1-5 (NaN included), or a repeated trial:
        one line naming the file and line.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SurgpathInputError("meta file is not text", path=path) from None
    out: dict[str, MetaRecord] = {}
    for i, line in enumerate(text.splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != 3 + len(GRS_ITEMS):
            raise SurgpathInputError(
                f"{len(fields)} fields, expected trial name, skill letter, GRS and "
                f"{len(GRS_ITEMS)} sub-scores",
                path=path,
                line=i,
            )
        name, letter = fields[0], fields[1].upper()  # "n" is the release's "N"
        if letter not in SKILL_LETTERS:
            raise SurgpathInputError(
                f"skill letter {letter!r} is not one of N, I, E", path=path, line=i
            )
        try:
            nums = [float(v) for v in fields[2 : 3 + len(GRS_ITEMS)]]
        except ValueError:
            raise SurgpathInputError(
                f"GRS scores must be numbers, got {' '.join(fields[2:])!r}", path=path, line=i
            ) from None
        checks = [("GRS", GRS_RANGE)] + [(f"GRS sub-score {g}", SUBSCORE_RANGE) for g in GRS_ITEMS]
        for (what, (lo, hi)), v, text in zip(checks, nums, fields[2:], strict=False):
            if not (math.isfinite(v) and lo <= v <= hi):
                raise SurgpathInputError(
                    f"{what} must be a number in {lo:g}-{hi:g}, got {text!r}", path=path, line=i
                )
        if name in out:
            raise SurgpathInputError(f"trial {name!r} listed twice", path=path, line=i)
        out[name] = MetaRecord(
            trial_id=name,
            letter=letter,
            grs=nums[0],
            subscores=dict(zip(GRS_ITEMS, nums[1:], strict=True)),
            line=i,
        )
    return out


def kinematic_columns(
    arms: Sequence[str], fields: Sequence[str]
) -> tuple[np.ndarray, tuple[str, ...]]:
    """0-based kinematics columns and channel names for a choice of arms and fields.

    One arm gives plain names (``x, y, z``); several arms of one side of the console give
    ``left_x, ..., right_x, ...``; a mix of master and slave arms gives ``slave_left_x, ...``.

    Parameters
    ----------
    arms : sequence of str
        Arms, in output order, from :data:`ARM_OFFSETS` (``master_left``, ``master_right``,
        ``slave_left``, ``slave_right``).
    fields : sequence of str
        Fields per arm, in output order, from :data:`FIELD_OFFSETS` (``xyz``, ``rotation``,
        ``linear_velocity``, ``rotational_velocity``, ``gripper``).

    Returns
    -------
    columns : ndarray of int64
        0-based column indices into the 76-column kinematics, arm by arm, field by field.
    names : tuple of str
        The matching channel names.

    Raises
    ------
    SurgpathInputError
        No arm or no field, an unknown arm or field, or a repeated arm or field.

    Examples
    --------
    >>> cols, names = kinematic_columns(["slave_left"], ["xyz"])
    >>> cols.tolist(), names
    ([38, 39, 40], ('x', 'y', 'z'))
    """
    arms, fields = list(arms), list(fields)
    if not arms:
        raise SurgpathInputError("choose at least one arm")
    if not fields:
        raise SurgpathInputError("choose at least one field")
    for a in arms:
        if a not in ARM_OFFSETS:
            raise SurgpathInputError(f"unknown arm {a!r}; choose from {list(ARM_OFFSETS)}")
    for f in fields:
        if f not in FIELD_OFFSETS:
            raise SurgpathInputError(f"unknown field {f!r}; choose from {list(FIELD_OFFSETS)}")
    if len(set(arms)) != len(arms) or len(set(fields)) != len(fields):
        raise SurgpathInputError("arms and fields must not repeat")
    same_console = len({a.split("_")[0] for a in arms}) == 1
    cols: list[int] = []
    names: list[str] = []
    for a in arms:
        prefix = "" if len(arms) == 1 else (a.split("_")[1] if same_console else a) + "_"
        for f in fields:
            off, chans = FIELD_OFFSETS[f]
            cols.extend(ARM_OFFSETS[a] + off + k for k in range(len(chans)))
            names.extend(prefix + c for c in chans)
    return np.asarray(cols, dtype=np.int64), tuple(names)


def _release_task(name: str) -> str | None:
    """The release's spelling of a task name given in any case, or None."""
    return next((t for t in TASKS if t.lower() == name.lower()), None)


def _pick_spelling(paths: list[Path], want: str | None, what: str, where: Path) -> Path:
    """Of names that differ only in case, the one spelled ``want``; raise if none is."""
    if len(paths) == 1:
        return paths[0]
    exact = [p for p in paths if p.name == want]
    if not exact:
        names = ", ".join(p.name for p in paths)
        expected = f"; expected {want}" if want else ""
        raise SurgpathInputError(
            f"{what} whose names differ only in case ({names}){expected}", path=where
        )
    return exact[0]


def _resolve_root(
    root: Path, tasks: Sequence[str] | None
) -> tuple[list[tuple[str, Path]], list[str]]:
    """(task in the release's spelling, its folder) to load, and the problems noted."""
    if not root.is_dir():
        raise SurgpathInputError("no such JIGSAWS folder", path=root)
    if isinstance(tasks, str):
        tasks = [tasks]
    # a single task folder given as the root
    if (root / "kinematics" / "AllGestures").is_dir():
        if tasks is not None and {t.lower() for t in tasks} != {root.name.lower()}:
            raise SurgpathInputError(f"this is the {root.name} folder only", path=root)
        return [(_release_task(root.name) or root.name, root)], []
    problems: list[str] = []
    if tasks is None:
        found = [t for t in sorted(root.iterdir()) if (t / "kinematics").is_dir()]
        if not found:
            raise SurgpathInputError(
                "no JIGSAWS task folder (<Task>/kinematics/AllGestures) here", path=root
            )
        names = [t.name for t in found]
    else:
        names = list(tasks)
        keys = {t.lower() for t in names}
        found = [p for p in sorted(root.iterdir()) if p.is_dir() and p.name.lower() in keys]
    wanted: dict[str, str] = {}  # each task once, in any case: lower case -> as first given
    for t in names:
        wanted.setdefault(t.lower(), t)
    out: list[tuple[str, Path]] = []
    for key, t in wanted.items():
        same = [p for p in found if p.name.lower() == key]
        if not same:
            have = [p.name for p in sorted(root.iterdir()) if (p / "kinematics").is_dir()]
            raise SurgpathInputError(f"no task folder {t!r} (found: {have})", path=root)
        task = _release_task(key)
        tdir = _pick_spelling(same, task, f"task folders for {task or key}", root)
        task = task or tdir.name
        for p in same:
            if p != tdir:
                problems.append(
                    f"{task}: folder {p.name} differs from {tdir.name} only in case (skipped)"
                )
        out.append((task, tdir))
    return out, problems


def load_jigsaws(
    root: str | Path,
    tasks: Sequence[str] | None = None,
    arms: Sequence[str] = ("slave_left", "slave_right"),
    fields: Sequence[str] = ("xyz",),
    progress: ProgressCallback | None = None,
    workers: int = 2,
) -> JigsawsResult:
    """Load JIGSAWS kinematics with skill labels from the original release layout.

    Parameters
    ----------
    root : str or Path
        The release folder holding ``Knot_Tying/``, ``Needle_Passing/``, ``Suturing/`` (any
        subset), or one task folder.
    tasks : str or sequence of str, optional
        Task folders to load (one name, or several), matched in any case; default every task
        folder present.
    arms : sequence of str
        Any of ``master_left``, ``master_right``, ``slave_left``, ``slave_right``.
    fields : sequence of str
        Any of ``xyz`` (tool tip, m), ``rotation`` (9), ``linear_velocity`` (m/s),
        ``rotational_velocity``, ``gripper``.
    progress : callable, optional
        ``progress(done, total, message)`` after each file.
    workers : int
        Threads parsing files (the vectorised parser releases the GIL for part of its work).

    Returns
    -------
    JigsawsResult
        ``trajectories`` (meta: ``trial_id``, ``subject``, ``task``, ``trial_number``,
        ``label``, ``skill_letter``, ``score`` = GRS total, ``grs_subscores``,
        ``source="jigsaws"``, ``arms``, ``fields``, ``path``; units ``m``) and ``problems``.

    Raises
    ------
    SurgpathInputError
        Missing root or task folder, a malformed meta file or kinematics file (one of a
        single row included), a meta file name that is a folder, or two folders or files
        of one name differing only in case, neither spelled as the release.

    Examples
    --------
    >>> res = load_jigsaws("data/jigsaws", tasks=["Knot_Tying"])  # doctest: +SKIP
    >>> res.trajectories[0].channels  # doctest: +SKIP
    ('left_x', 'left_y', 'left_z', 'right_x', 'right_y', 'right_z')
    """
    task_dirs, problems = _resolve_root(Path(root), tasks)
    cols, channels = kinematic_columns(arms, fields)
    # (file, task, trial id, subject, number, meta record, index of its no-meta-line problem)
    jobs: list[tuple[Path, str, str, str, int, MetaRecord | None, int | None]] = []
    for task, tdir in task_dirs:
        kdir = tdir / "kinematics" / "AllGestures"
        if not kdir.is_dir():
            raise SurgpathInputError("no kinematics/AllGestures folder", path=tdir)
        mname = f"meta_file_{task}.txt"
        metas = [p for p in sorted(tdir.iterdir()) if p.name.lower() == mname.lower()]
        meta: dict[str, MetaRecord] = {}
        if metas:
            mpath = _pick_spelling(metas, mname, "meta files", tdir)
            if not mpath.is_file():
                what = "a folder" if mpath.is_dir() else "not a regular file"
                raise SurgpathInputError(f"is {what}, not the task's meta file", path=mpath)
            problems.extend(
                f"{task}: {p.name} differs from {mpath.name} only in case (ignored)"
                for p in metas
                if p != mpath
            )
            meta = read_meta_file(mpath)
            if not meta:
                problems.append(
                    f"{task}: meta file {mpath.name} is empty; trials loaded without labels"
                )
        else:
            problems.append(f"{task}: no meta file {mname}; trials loaded without labels")
        spellings: dict[str, list[Path]] = {}
        for p in sorted(kdir.iterdir()):
            if p.suffix.lower() != ".txt":
                continue
            m = _TRIAL_RE_ANY_CASE.match(p.stem)
            if m is None or m["task"].lower() != task.lower():
                problems.append(f"{task}: unexpected file name {p.name} (skipped)")
                continue
            name = f"{task}_{m['subject'].upper()}{m['number']}"
            spellings.setdefault(name, []).append(p)
        if not spellings:
            problems.append(f"{task}: no kinematics files in {kdir.relative_to(tdir)}")
        files: dict[str, Path] = {}
        for name in sorted(spellings):
            same = spellings[name]
            files[name] = _pick_spelling(same, f"{name}.txt", f"kinematics files for {name}", kdir)
            problems.extend(
                f"{task}: {p.name} is another file for trial {name} "
                f"({files[name].name} loaded; skipped)"
                for p in same
                if p != files[name]
            )
        for name, rec in meta.items():
            if name not in files:
                problems.append(
                    f"{task}: meta line {rec.line} names {name} but there is no kinematics "
                    f"file {name}.txt"
                )
        for name, p in files.items():
            _, subject, number = parse_trial_name(name)
            rec = meta.get(name)
            noted = None
            if rec is None and meta:
                noted = len(problems)
                problems.append(f"{task}: {p.name} has no meta line; loaded with label None")
            jobs.append((p, task, name, subject, number, rec, noted))

    def parse(
        job: tuple[Path, str, str, str, int, MetaRecord | None, int | None],
    ) -> np.ndarray | None:
        try:
            values = parse_numeric_table(job[0], N_COLUMNS, cols, check_all=True)
        except EmptyTableError:
            return None
        if values.shape[0] < MIN_ROWS:
            raise SurgpathInputError(
                f"only {values.shape[0]} row of kinematics; a trial needs at least "
                f"{MIN_ROWS} (a truncated file?)",
                path=job[0],
            )
        return values

    trajs: list[Trajectory] = []
    report(progress, 0, len(jobs), "reading kinematics")
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        for done, (job, values) in enumerate(zip(jobs, pool.map(parse, jobs), strict=True), 1):
            p, task, name, subject, number, rec, noted = job
            report(progress, done, len(jobs), name)
            if values is None:
                if noted is None:
                    problems.append(f"{task}: empty kinematics file {p.name} (skipped)")
                else:  # one line for the trial, in place of its no-meta-line problem
                    problems[noted] = (
                        f"{task}: empty kinematics file {p.name}, and no meta line (skipped)"
                    )
                continue
            meta_out = {
                "trial_id": name,
                "subject": subject,
                "task": task,
                "trial_number": number,
                "label": SKILL_LETTERS[rec.letter] if rec else None,
                "skill_letter": rec.letter if rec else None,
                "score": rec.grs if rec else None,
                "grs_subscores": dict(rec.subscores) if rec else None,
                "source": "jigsaws",
                "arms": list(arms),
                "fields": list(fields),
                "path": str(p),
            }
            trajs.append(Trajectory(values, channels, rate=RATE_HZ, units="m", meta=meta_out))
    return JigsawsResult(trajectories=trajs, problems=problems)


# ------------------------------------------------------------ kinematics text parsing
class EmptyTableError(SurgpathInputError):
    """The file has no data rows (empty or whitespace only)."""


def parse_numeric_table(
    path: str | Path,
    n_columns: int,
    columns: np.ndarray | Sequence[int] | None = None,
    check_all: bool = False,
) -> np.ndarray:
    """Read a table of ``n_columns`` whitespace-separated numbers a row, no header.

    The JIGSAWS release writes every row with the same fixed-width layout (``%15.8f`` cells
    joined by a space). For such a file the fields of *every* row are counted with
    vectorised byte operations, then only the requested columns are converted: straight
    from the fixed-width cells for a few columns (the usual xyz selections: 1.4-3x faster
    than :func:`numpy.loadtxt` of the file in ``benchmarks/bench_loaders.py``), else with
    numpy's C parser (for more than 40 columns on every column, as it checks the field
    count itself). Any other file, and any
    error, goes through a line-by-line path that names the file and line exactly.
    A UTF-8 byte order mark at the start is ignored.

    Parameters
    ----------
    path : str or Path
        The text file.
    n_columns : int
        Fields every row must have (76 for JIGSAWS kinematics).
    columns : sequence of int, optional
        0-based columns to return, in that order; all by default.
    check_all : bool
        Also refuse text (any byte but whitespace, digits, ``.+-eE``) in the columns not
        returned, with the error that reading every column gives, so that whether a file is
        well-formed does not depend on ``columns``. One pass over the bytes; what those
        bytes can still spell wrongly there (``1.2.3``, ``1e999``) is not converted.

    Returns
    -------
    ndarray, shape (T, len(columns))
        float64 values.

    Raises
    ------
    EmptyTableError
        The file is empty or holds only whitespace.
    SurgpathInputError
        A row with the wrong number of fields, text in a number field, or a NaN/inf in a
        returned column (with ``check_all``, in any column), a NUL or other control byte
        (anything below a space but tab, CR, LF, VT and FF) anywhere: one line naming the
        file and the 1-based line.
    """
    path = Path(path)
    cols = np.arange(n_columns) if columns is None else np.asarray(columns, dtype=np.int64)
    if cols.size and (cols.min() < 0 or cols.max() >= n_columns):
        raise ValueError(f"columns must lie in 0..{n_columns - 1}")
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SurgpathInputError("no such file", path=path) from None
    except IsADirectoryError:
        raise SurgpathInputError("is a folder, expected a text file", path=path) from None
    if raw.startswith(_BOM):
        raw = raw[len(_BOM) :]
    if not raw.strip():
        raise EmptyTableError("empty file (no data rows)", path=path)
    _check_no_control_bytes(raw, path)
    values = _parse_fast(raw, n_columns, cols, path)
    if values is None:
        values = _parse_general(raw, n_columns, cols, path)
    _check_finite(values, raw, path)
    if check_all and cols.size < n_columns and not _only_number_bytes(raw):
        # text somewhere: read every column for the error a full read gives
        _check_finite(_parse_general(raw, n_columns, np.arange(n_columns), path), raw, path)
    return values


def _check_no_control_bytes(raw: bytes, path: Path) -> None:
    """Refuse a NUL or other control byte (not tab, CR, LF, VT or FF), naming its line.

    The fast paths count every byte up to a space as whitespace, where Python's split
    does not: a block of NULs (a file cut short by a crash) or a stray control character
    must not read as a separator. Two vectorised minimums over the bytes.
    """
    a = np.frombuffer(raw, dtype=np.uint8)
    # bytes 0-8 are below tab; 14-31 are 0-17 after subtracting 14 (the others wrap above)
    if int(a.min()) >= 9 and int((a - np.uint8(14)).min()) >= 32 - 14:
        return
    ok = bytes(range(9, 14)) + bytes(range(32, 256))
    pos = len(raw) - len(raw.lstrip(ok))  # the first byte not in ok
    raise SurgpathInputError(
        f"control byte {raw[pos : pos + 1]!r} (not a text file of numbers)",
        path=path,
        line=raw.count(b"\n", 0, pos) + 1,
    )


def _only_number_bytes(raw: bytes) -> bool:
    """Whether every byte is whitespace (<= 32), a digit or one of ``.+-eE``.

    Three vectorised passes (a few ms for the 80 MB of knot tying) where no byte is above
    ``9``, as in the release's ``%15.8f`` files; else the exact, slower byte filter.
    """
    a = np.frombuffer(raw, dtype=np.uint8)
    if a.max() > ord("9"):
        return not raw.translate(None, _NUMBER_BYTES)  # letters, or an exponent's e/E
    # minus 0x21, "!".."*" become 0..9 and whitespace wraps round to 0xdf..0xff; "+-."
    # and digits stay above, as do "," and "/" (looked for apart)
    lowest = int((a - np.uint8(0x21)).min())
    return lowest >= ord("+") - 0x21 and b"," not in raw and b"/" not in raw


def _check_finite(values: np.ndarray, raw: bytes, path: Path) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        raise SurgpathInputError("NaN or infinite value", path=path, line=_row_line(raw, row))


def _parse_fast(raw: bytes, n_columns: int, cols: np.ndarray, path: Path) -> np.ndarray | None:
    """The fast paths; None when they do not apply or cannot name an error exactly."""
    try:
        if cols.size > _USECOLS_MAX:
            # numpy's C parser checks that every row has as many fields as the first
            values = np.loadtxt(io.BytesIO(raw), dtype=np.float64, ndmin=2)
            return values[:, cols] if values.shape[1] == n_columns else None
        rows = _fixed_width_rows(raw, n_columns, path)
        if rows is None:
            return None
        if cols.size <= _CELLS_MAX:
            values = _convert_cells(rows, cols)
            if values is not None:
                return values
        return np.loadtxt(io.BytesIO(raw), dtype=np.float64, usecols=cols.tolist(), ndmin=2)
    except ValueError:
        return None  # the general path names the bad line


def _fixed_width_rows(raw: bytes, n_columns: int, path: Path) -> np.ndarray | None:
    """The file as a (rows, line width) byte matrix, every row's fields counted.

    Returns None when the file is not fixed-width (every line the same length); raises
    :class:`SurgpathInputError` naming the first row without ``n_columns`` fields. Counting
    runs on blocks of rows so the temporaries stay in cache.
    """
    if not raw.endswith(b"\n"):
        raw = raw + b"\n"
    width = raw.find(b"\n") + 1
    if width <= 1 or len(raw) % width:
        return None
    buf = np.frombuffer(raw, dtype=np.uint8).reshape(-1, width)
    if not np.all(buf[:, -1] == 10):
        return None
    for start in range(0, buf.shape[0], _BLOCK_ROWS):
        tok = buf[start : start + _BLOCK_ROWS, :-1] > _WS
        # fields a row = rising edges whitespace -> non-whitespace
        counts = np.count_nonzero(tok[:, 1:] > tok[:, :-1], axis=1) + tok[:, 0]
        wrong = np.flatnonzero(counts != n_columns)
        if wrong.size:
            r = int(wrong[0])
            raise SurgpathInputError(
                f"{int(counts[r])} fields, expected {n_columns}", path=path, line=start + r + 1
            )
    return buf


def _convert_cells(buf: np.ndarray, cols: np.ndarray) -> np.ndarray | None:
    """Convert columns straight from fixed-width cells; None if cells are not aligned.

    With every row holding exactly the right number of fields, whitespace at each
    separator of the first row and a non-blank last character in each of its cells on
    every row mean each cell holds exactly one field (right-aligned numbers).
    """
    tok0 = buf[0, :-1] > _WS
    ends = np.flatnonzero(tok0 & ~np.r_[tok0[1:], False]) + 1
    seps = ends[:-1]
    if not (np.all(buf[:, seps] <= _WS) and np.all(buf[:, ends - 1] > _WS)):
        return None
    lo = np.r_[0, seps + 1]
    hi = np.r_[seps, buf.shape[1] - 1]
    out = np.empty((buf.shape[0], cols.size), dtype=np.float64)
    for k, c in enumerate(cols):
        s, e = int(lo[c]), int(hi[c])
        cell = np.ascontiguousarray(buf[:, s:e]).view(f"S{e - s}").reshape(-1)
        out[:, k] = cell.astype(np.float64)  # ValueError: the caller falls back
    return out


def _parse_general(raw: bytes, n_columns: int, cols: np.ndarray, path: Path) -> np.ndarray:
    """Line by line: blank lines skipped, exact errors with 1-based line numbers."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SurgpathInputError("not a text file", path=path) from None
    rows: list[list[str]] = []
    lines: list[int] = []
    for i, line in enumerate(text.splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != n_columns:
            raise SurgpathInputError(
                f"{len(fields)} fields, expected {n_columns}", path=path, line=i
            )
        rows.append(fields)
        lines.append(i)
    table = np.array(rows, dtype=object)[:, cols]
    try:
        return np.asarray(table, dtype=np.float64)
    except ValueError:
        pass
    for r, fields in enumerate(table):
        for k, cell in enumerate(fields):
            try:
                float(cell)
            except ValueError:
                raise SurgpathInputError(
                    f"field {int(cols[k]) + 1}: {cell!r} is not a number", path=path, line=lines[r]
                ) from None
    raise SurgpathInputError("could not parse the numbers", path=path)  # pragma: no cover


def _row_line(raw: bytes, row: int) -> int:
    """1-based line number of the ``row``-th non-blank line."""
    seen = -1
    for i, line in enumerate(raw.splitlines(), start=1):
        if line.strip():
            seen += 1
            if seen == row:
                return i
    return row + 1  # pragma: no cover
