"""The project's own CSV format: one trajectory CSV, or a dataset folder.

A dataset folder has ``manifest.csv`` (``trial_id,path,label,score,subject,task``) and is read
with :func:`surgpath.trajectory.read_dataset`; synthetic data is written this way. A folder
of trajectory CSVs *without* a manifest is read too: every ``*.csv`` (with its sidecar),
sorted by name, the trial id defaulting to the file stem; ``manifest.csv``,
``skill_scores.csv`` and a video's ``*.truth.csv`` boxes are not trajectories.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import JSON_ERRORS, check_folder_kind, csv_rows, read_text, some_names
from surgpath.progress import ProgressCallback, report
from surgpath.trajectory import (
    SIDECAR_FORMAT,
    Trajectory,
    empty_reason,
    read_dataset,
    read_manifest,
    read_trajectory,
    sidecar_path,
)

# columns a manifest's header must name (a cell may be empty: not known); read_manifest
# itself requires only trial_id and path
_REQUIRED_COLUMNS = ("trial_id", "path", "label", "subject")

# CSVs that are not trajectories and may sit in a folder of them (a rendered video's
# ground-truth boxes, ``<video>.truth.csv``, beside the trajectory tracked from it)
_NOT_TRAJECTORIES = {"manifest.csv", "skill_scores.csv"}
_NOT_TRAJECTORY_SUFFIX = ".truth.csv"


def load_csv(
    source: str | Path,
    allow_nan: bool = False,
    progress: ProgressCallback | None = None,
    problems: list[str] | None = None,
) -> list[Trajectory]:
    """Load a trajectory CSV, a dataset folder with ``manifest.csv``, or a folder of CSVs.

    Parameters
    ----------
    source : str or Path
        A ``.csv`` file or a folder.
    allow_nan : bool
        Accept empty cells / NaN as gaps (e.g. lost tracking frames).
    progress : callable, optional
        ``progress(done, total, message)`` per file (folders without a manifest).
    problems : list of str, optional
        When given, a folder's trial files that are missing, empty or header-only are
        skipped and named here, and so are trials without a label (loaded), as the other
        formats' loaders do; without it they are errors. In a folder without a manifest, a
        file whose trial id another file already had is skipped and named here (an error
        without it). In a folder with one, a trajectory CSV beside the listed ones that the
        manifest does not list gets a line starting ``note:`` (it is not loaded). A
        malformed file is an error either way.

    Returns
    -------
    list of Trajectory
        ``meta['source']`` is set to ``csv`` where the file did not name a source.

    Raises
    ------
    SurgpathInputError
        A missing path, a folder with no CSVs, or any bad file (see
        :func:`surgpath.trajectory.read_trajectory`).
    """
    source = Path(source)
    if source.is_file():
        trajs = [read_trajectory(source, allow_nan=allow_nan)]
        if not trajs[0].trial_id:  # as in a folder: the file's stem names the trial
            trajs = [trajs[0].with_meta(trial_id=source.stem)]
    elif source.is_dir():
        if (source / "manifest.csv").is_file():
            check_manifest(source)
            trajs = read_dataset(source, allow_nan=allow_nan, problems=problems)
            if problems is not None:
                problems.extend(_unlisted_notes(source))
        else:
            files = sorted(
                p
                for p in source.glob("*.csv")
                if p.name.lower() not in _NOT_TRAJECTORIES
                and not p.name.lower().endswith(_NOT_TRAJECTORY_SUFFIX)
            )
            if not files:
                raise SurgpathInputError(
                    "folder has neither manifest.csv nor trajectory CSVs", path=source
                )
            trajs = []
            first: dict[str, str] = {}  # trial id -> the file it was first read from
            for k, p in enumerate(files):
                reason = None if problems is None else empty_reason(p)
                if reason is not None:
                    problems.append(f"{p.name}: {reason} (skipped)")
                    continue
                t = read_trajectory(p, allow_nan=allow_nan)
                if not t.trial_id:
                    t = t.with_meta(trial_id=p.stem)
                report(progress, k + 1, len(files), p.name)
                if t.trial_id in first:
                    msg = f"trial_id {t.trial_id!r} of {p.name} repeats that of {first[t.trial_id]}"
                    if problems is None:
                        raise SurgpathInputError(msg, path=source)
                    problems.append(f"{p.name}: {msg} (skipped)")
                    continue
                first[t.trial_id] = p.name
                trajs.append(t)
            if problems is not None:
                problems.extend(f"{t.trial_id}: no label" for t in trajs if t.label is None)
    else:
        raise SurgpathInputError("no such file or folder", path=source)
    check_one_kind(trajs, source)
    return [t if t.meta.get("source") else t.with_meta(source="csv") for t in trajs]


def check_manifest(folder: str | Path) -> None:
    """Refuse a manifest whose rows cannot make a data set, before any trial is read.

    On top of :func:`surgpath.trajectory.read_manifest`'s checks: the header names the
    ``label`` and ``subject`` columns (a cell may be empty; a missing or misspelt column
    would silently leave every trial unlabelled or of no subject); no row has an empty
    ``path`` (it would name the data set folder itself) or a path that is a folder; no
    two rows name the same trial file (also through a link), which would put one
    recording in two trials, under two subjects a leak across leave-one-user-out folds.

    Parameters
    ----------
    folder : str or Path
        A data set folder with ``manifest.csv``.

    Raises
    ------
    SurgpathInputError
        One line naming ``manifest.csv`` and the line at fault (both lines for a repeated
        file).
    """
    folder = Path(folder)
    records = read_manifest(folder, require_files=False)  # its own errors come first
    mpath = folder / "manifest.csv"
    hline, header = csv_rows(read_text(mpath, "not a UTF-8 text file"), mpath)[0]
    missing = [c for c in _REQUIRED_COLUMNS if c not in {h.strip() for h in header}]
    if missing:
        raise SurgpathInputError(
            f"manifest header lacks {missing} (the columns are "
            "trial_id,path,label,score,subject,task; a cell may be left empty)",
            path=mpath,
            line=hline,
        )
    first: dict[object, dict] = {}  # the trial file's identity -> the first row naming it
    for rec in records:
        p = Path(rec["path"])
        if os.path.abspath(p) == os.path.abspath(folder):
            raise SurgpathInputError(
                f"trial {rec['trial_id']!r} has an empty path (it names the data set folder)",
                path=mpath,
                line=rec["line"],
            )
        if p.is_dir():
            raise SurgpathInputError(
                f"path {os.path.relpath(p, folder)!r} of trial {rec['trial_id']!r} is a "
                "folder, not a trajectory CSV",
                path=mpath,
                line=rec["line"],
            )
        key = _file_key(p)
        if key in first:
            was = first[key]
            raise SurgpathInputError(
                f"trial {rec['trial_id']!r} (subject {rec['subject']!r}) names the file "
                f"{os.path.relpath(p, folder)!r} of trial {was['trial_id']!r} (subject "
                f"{was['subject']!r}, line {was['line']}); each trial needs its own file",
                path=mpath,
                line=rec["line"],
            )
        first[key] = rec


def _file_key(path: Path) -> object:
    """What two names of one file share: device and inode if it exists, else its real path."""
    try:
        st = path.stat()
    except OSError:
        return os.path.normcase(os.path.realpath(path))
    return (st.st_dev, st.st_ino)


def check_one_kind(trajs: list[Trajectory], source: str | Path) -> None:
    """Refuse a data set whose trials are in different units or have different channels.

    A model is trained, and a path built, on one kind of motion: a trial in pupil units
    among mm ones, or one with ``z`` among planar ones, would be read as the others are
    (its numbers off by a factor, or a channel dropped) without a word.

    Parameters
    ----------
    trajs : list of Trajectory
        The trials loaded from ``source``.
    source : str or Path
        The data set, named in the error.

    Raises
    ------
    SurgpathInputError
        One line naming the first trial of the rarer kind (of two equally common, the
        kind met second), its units or channels and the others'.
    """
    for what, kind in (
        ("units", lambda t: repr(t.units)),
        ("channels", lambda t: ",".join(t.channels)),
    ):
        kinds = [kind(t) for t in trajs]
        counts: dict[str, int] = {}
        for k in kinds:
            counts[k] = counts.get(k, 0) + 1
        if len(counts) < 2:
            continue
        common = max(counts, key=lambda k: counts[k])  # the first met, of a tie
        i = next(i for i, k in enumerate(kinds) if k != common)
        t = trajs[i]
        raise SurgpathInputError(
            f"trial {t.trial_id!r} has {what} {kinds[i]}, but {counts[common]} of the "
            f"{len(trajs)} trials have {what} {common}; a data set must be of one kind",
            path=t.meta.get("path") or source,
        )


NOTE_PREFIX = "note: "
"""Start of a :func:`load_csv` problem line that is only a remark (not a damaged trial)."""


def _unlisted_notes(folder: Path) -> list[str]:
    """``note:`` lines for trajectory CSVs beside a manifest's files that it does not list."""
    try:
        listed = {os.path.abspath(r["path"]) for r in read_manifest(folder, require_files=False)}
    except SurgpathInputError:
        return []
    # the folders of the listed files, inside the data set's folder: a row pointing
    # elsewhere (``../other/T.csv``) is no reason to list that other folder's files
    inside = os.path.abspath(folder)
    parents = {Path(p).parent for p in listed}
    where = {folder} | {d for d in parents if os.path.commonpath([inside, d]) == inside}
    notes = []
    for d in sorted(where):
        if not d.is_dir():
            continue
        for p in sorted(d.glob("*.csv")):
            name = p.name.lower()
            if name in _NOT_TRAJECTORIES or name.endswith(_NOT_TRAJECTORY_SUFFIX):
                continue
            if os.path.abspath(p) not in listed:
                rel = os.path.relpath(p, folder)
                notes.append(f"{NOTE_PREFIX}{rel}: not listed in manifest.csv (not loaded)")
    return notes


def check_replaceable_dataset(folder: str | Path) -> Path:
    """Refuse to replace a folder that is not a surgpath dataset folder (or empty).

    The counterpart of :func:`surgpath.io_utils.check_replaceable` for dataset folders
    (``synth trajectories --overwrite``): the folder may hold ``manifest.csv`` (readable,
    required), ``synth.json`` and ``trials/``, and ``trials/`` only the CSVs the manifest
    lists and their sidecars. Anything else (a user's notes, another project, the
    folder of a typo) is named and the folder is not replaced.

    Parameters
    ----------
    folder : str or Path
        The output folder.

    Returns
    -------
    Path
        ``folder``.

    Raises
    ------
    SurgpathInputError
        ``folder`` is a file, or a non-empty folder that is not a dataset folder.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> _ = (d / "notes.txt").write_text("x")
    >>> check_replaceable_dataset(d)
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: ...: exists and is not a surgpath dataset folder (...
    """
    return check_folder_kind(folder, "surgpath dataset", _not_a_dataset)


def _not_a_dataset(dest: Path, entries: list[str]) -> str:
    """Why the non-empty ``dest`` is not a dataset folder that may be replaced ("": it is)."""
    if not (dest / "manifest.csv").is_file():
        return f"no manifest.csv; it holds {some_names(entries)}"
    try:
        records = read_manifest(dest, require_files=False)
    except SurgpathInputError as err:
        return f"its manifest.csv is not readable: {err.message}"
    allowed = {"manifest.csv": "file", "synth.json": "file", "trials": "dir"}
    foreign = [
        n
        for n in entries
        if n not in allowed
        or (dest / n).is_symlink()
        or ((dest / n).is_dir() != (allowed[n] == "dir"))
    ]
    trials = dest / "trials"
    if trials.is_dir() and not trials.is_symlink():
        ok = set()
        for r in records:
            p = Path(os.path.abspath(r["path"]))
            ok |= {p, Path(os.path.abspath(sidecar_path(p)))}
        foreign += [
            f"trials/{q.name}"
            for q in sorted(trials.iterdir())
            if q.is_symlink() or not q.is_file() or Path(os.path.abspath(q)) not in ok
        ]
    if foreign:
        return f"it also holds {some_names(foreign)}, which such a folder does not"
    return ""


def check_trajectory_out(path: str | Path, overwrite: bool = False) -> Path:
    """Refuse a trajectory CSV (and its sidecar) that would replace what is not one.

    Never, even with ``overwrite``: a name that is not a trajectory's in a folder of them
    (``manifest.csv``, ``skill_scores.csv``, ``*.truth.csv``, which :func:`load_csv`
    skips), a sidecar ``<stem>.json`` that exists and is not a trajectory sidecar (a
    dataset's ``synth.json``, a synthetic video's ``<stem>.json``, any other JSON), or a
    rendered video's tip path (``<video>.trajectory.csv``), or a trial a dataset's
    ``manifest.csv`` lists (:func:`surgpath.output_files.check_not_a_trial`: replacing it
    would change the dataset under its manifest). Without ``overwrite``: an existing CSV or
    sidecar at all. The same rules keep ``track --out`` off a video's
    files (:func:`surgpath.tracking.kinematics.check_export_path`).

    Parameters
    ----------
    path : str or Path
        The ``.csv`` to write.
    overwrite : bool
        Replace an existing trajectory CSV and its sidecar.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SurgpathInputError
        One line naming the file that would be replaced and what it is.
    """
    out = Path(path)
    name = out.name.lower()
    if name in _NOT_TRAJECTORIES or name.endswith(_NOT_TRAJECTORY_SUFFIX):
        what = {
            "manifest.csv": "a dataset's manifest",
            "skill_scores.csv": "a score table",
        }.get(name, "a video's ground truth")
        raise SurgpathInputError(
            f"is the name of {what}, not of a trajectory; choose another --out", path=out
        )
    side = sidecar_path(out)
    if side.exists() or side.is_symlink():
        what = _not_a_trajectory_sidecar(side)
        if what:
            raise SurgpathInputError(
                f"its sidecar {side.name} would replace {what}; not overwritten, choose "
                "another --out",
                path=out,
            )
    if name.endswith(".trajectory.csv"):
        video_json = out.with_name(out.name[: -len(".trajectory.csv")] + ".json")
        if (_json_object(video_json) or {}).get("format") == _video_format():
            raise SurgpathInputError(
                "is a synthetic video's rendered tip path; not overwritten, choose another --out",
                path=out,
            )
    from surgpath.output_files import check_not_a_trial

    check_not_a_trial(out)
    if not overwrite:
        for q in (out, side):
            if q.exists() or q.is_symlink():
                raise SurgpathInputError(
                    "exists; not overwritten (use --overwrite to replace it)", path=q
                )
    return out


def _video_format() -> str:
    from surgpath.tracking.render import SIDECAR_FORMAT as VIDEO_FORMAT

    return VIDEO_FORMAT


def _json_object(path: Path) -> dict | None:
    """A JSON file's object; None for an unreadable file or other JSON."""
    try:
        info = json.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, *JSON_ERRORS):  # unreadable, not UTF-8, not JSON, too deep
        return None
    return info if isinstance(info, dict) else None


def _not_a_trajectory_sidecar(side: Path) -> str:
    """What the existing JSON ``side`` is if not a trajectory sidecar (empty: it is one).

    A sidecar without ``format`` counts as one, as :func:`read_trajectory` reads it, unless
    it is a synthetic dataset's record (``synth.json``, a ``generator`` field).
    """
    info = _json_object(side)
    if info is None:
        return "a file that is not a JSON trajectory sidecar"
    fmt = info.get("format")
    if side.name == "synth.json" or (fmt is None and "generator" in info):
        return "a synthetic dataset's record (synth.json)"
    if fmt in (None, SIDECAR_FORMAT):
        return ""
    if fmt == _video_format():
        return "a synthetic video's sidecar (its true pupil size and seed)"
    return f"a JSON file that is not a trajectory sidecar (format {fmt!r})"
