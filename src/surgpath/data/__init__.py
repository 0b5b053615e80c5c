"""Data sets in, trajectories out: JIGSAWS, Cataract-LMM, the project's CSV folders.

:func:`load_dataset` reads any of them (the format is detected from the folder's layout);
:func:`load_source` also returns the problems found (missing or empty files, trials
without labels) and the format used.

Examples
--------
>>> from surgpath.data import load_dataset  # doctest: +SKIP
>>> trajs = load_dataset("data/jigsaws", tasks=["Suturing"])  # doctest: +SKIP
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from surgpath.errors import SurgpathInputError
from surgpath.progress import ProgressCallback
from surgpath.trajectory import Trajectory

FORMATS = ("jigsaws", "cataract-lmm", "csv")


@dataclass
class LoadResult:
    """Trajectories loaded from a source, the problems noted, and the format used."""

    trajectories: list[Trajectory] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    format: str = ""


def _is_jigsaws(path: Path) -> bool:
    if (path / "kinematics" / "AllGestures").is_dir():
        return True
    return any((p / "kinematics" / "AllGestures").is_dir() for p in path.iterdir() if p.is_dir())


def _is_cataract(path: Path) -> bool:
    if (path / "4_Instrument_Tracking").is_dir() or (path / "5_Skill_Assessment").is_dir():
        return True
    if any(path.glob("TR_*.json")) or any(path.glob("TR_*/TR_*.json")):
        return True
    if (path / "skill_scores.csv").is_file():
        return True
    return any(path.glob("annotations/TR_*/TR_*.json"))


def detect_format(source: str | Path) -> str:
    """Guess the format of a data source from its layout.

    Parameters
    ----------
    source : str or Path
        A data folder or a single trajectory CSV / tracking JSON.

    Returns
    -------
    str
        ``csv`` (a trajectory CSV, a folder with ``manifest.csv`` or of CSVs), ``jigsaws``
        (task folders with ``kinematics/AllGestures``, or one task folder), or
        ``cataract-lmm`` (``4_Instrument_Tracking``/``5_Skill_Assessment``, ``TR_*.json``
        clips or a ``skill_scores.csv``; a single ``.json`` file too).

    Raises
    ------
    SurgpathInputError
        The path is missing or has none of these layouts.
    """
    path = Path(source)
    if path.is_file():
        suffix = path.suffix.lower()
        if suffix == ".csv":
            return "csv"
        if suffix == ".json":
            return "cataract-lmm"
        raise SurgpathInputError(
            "cannot tell the format of this file (expected a .csv trajectory or a .json "
            "tracking clip)",
            path=path,
        )
    if not path.is_dir():
        raise SurgpathInputError("no such file or folder", path=path)
    if (path / "manifest.csv").is_file():
        return "csv"
    if _is_jigsaws(path):
        return "jigsaws"
    if _is_cataract(path):
        return "cataract-lmm"
    if any(path.glob("*.csv")):
        return "csv"
    raise SurgpathInputError(
        "not a data set: expected manifest.csv or trajectory CSVs, JIGSAWS task folders "
        "(<Task>/kinematics/AllGestures) or Cataract-LMM tracking JSONs; pass --format",
        path=path,
    )


def load_source(
    source: str | Path,
    format: str | None = None,
    tasks: Sequence[str] | None = None,
    progress: ProgressCallback | None = None,
    *,
    strict_csv: bool = False,
    **options: Any,
) -> LoadResult:
    """Load a data source; see :func:`load_dataset`. Also returns problems and the format.

    Parameters
    ----------
    source : str or Path
        See :func:`load_dataset`.
    format : {"jigsaws", "cataract-lmm", "csv"}, optional
        Default: detected with :func:`detect_format`.
    tasks : sequence of str, optional
        Keep only these tasks (an error names the tasks present when one is missing).
    progress : callable, optional
        ``progress(done, total, message)``.
    strict_csv : bool
        For the CSV format: refuse a missing, empty or header-only trial file (as
        :func:`load_dataset` does, since the project's own data sets have no such gaps)
        instead of listing it as a problem. The JIGSAWS release does have such gaps, so
        they are problems there either way.
    **options
        The loader's own options (see :func:`load_dataset`).

    Returns
    -------
    LoadResult
        Trajectories, problems (missing or empty files, unlabelled trials) and the format.

    Raises
    ------
    SurgpathInputError
        Unknown format, options not valid for the format, a missing task, or a bad file
        (one line naming the file and line).
    """
    fmt = detect_format(source) if format is None else format
    if fmt not in FORMATS:
        raise SurgpathInputError(f"unknown format {fmt!r}; choose from {FORMATS}")
    if isinstance(tasks, str):
        tasks = [tasks]
    from surgpath.data.cataract_lmm import load_cataract_lmm
    from surgpath.data.csvdir import load_csv
    from surgpath.data.jigsaws import load_jigsaws

    loader = {"jigsaws": load_jigsaws, "cataract-lmm": load_cataract_lmm, "csv": load_csv}[fmt]
    allowed = set(inspect.signature(loader).parameters) - {
        "root",
        "source",
        "progress",
        "tasks",
        "problems",
    }
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise SurgpathInputError(
            f"option(s) {unknown} not valid for the {fmt} format (valid: {sorted(allowed)})"
        )
    if fmt == "jigsaws":
        res = load_jigsaws(source, tasks=tasks, progress=progress, **options)
        return LoadResult(res.trajectories, res.problems, fmt)
    problems: list[str] = []
    if fmt == "cataract-lmm":
        res2 = load_cataract_lmm(source, progress=progress, **options)
        trajs, problems = res2.trajectories, res2.problems
    else:
        noted = None if strict_csv else problems
        trajs = load_csv(source, progress=progress, problems=noted, **options)
    if tasks is not None:
        have = sorted({t.task for t in trajs})
        missing = [t for t in tasks if t not in have]
        if missing:
            raise SurgpathInputError(f"no trials of task(s) {missing} (tasks here: {have})")
        trajs = [t for t in trajs if t.task in tasks]
    return LoadResult(trajs, problems, fmt)


def load_dataset(
    source: str | Path,
    format: str | None = None,
    **options: Any,
) -> list[Trajectory]:
    """Load every trial of a data source as trajectories.

    Parameters
    ----------
    source : str or Path
        A JIGSAWS release folder (or one task folder), a Cataract-LMM folder (or one tracking
        JSON), a dataset folder with ``manifest.csv`` (e.g. synthetic data), a folder of
        trajectory CSVs, or one trajectory CSV.
    format : {"jigsaws", "cataract-lmm", "csv"}, optional
        Default: detected with :func:`detect_format`.
    **options
        ``tasks`` (any format: keep these tasks), ``progress``, and the loader's own options:
        :func:`surgpath.data.jigsaws.load_jigsaws` (``arms``, ``fields``),
        :func:`surgpath.data.cataract_lmm.load_cataract_lmm` (``scores``, ``reference``,
        ``tool``, ``threshold``, ``diameter_mm``, ``units``, ``per_frame_scale``),
        :func:`surgpath.data.csvdir.load_csv` (``allow_nan``).

    Returns
    -------
    list of Trajectory
        Problems (JIGSAWS files missing or empty, unlabelled trials) are dropped here; use
        :func:`load_source` to see them. A CSV data set's missing or empty trial file is
        an error here.
    """
    return load_source(source, format=format, strict_csv=True, **options).trajectories


__all__ = ["FORMATS", "LoadResult", "detect_format", "load_dataset", "load_source"]
